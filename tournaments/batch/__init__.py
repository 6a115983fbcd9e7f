"""``arena batch``: a declared evaluation run (a TOML config) that runs competitions and writes their report."""
