"""The ``arena`` subcommands, one module each; :mod:`arena.cli.app` puts them together."""
