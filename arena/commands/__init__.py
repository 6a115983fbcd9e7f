"""The ``arena`` subcommands, one module each; :mod:`arena.cli` puts them together."""
