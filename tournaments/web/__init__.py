"""``arena serve``: the arena in the browser (standings that follow a results file, stored games replayed,
live matches and a human player), a Starlette app of plain HTML, CSS and JavaScript shipped in the package."""
