"""The ``arena`` command line: :mod:`arena.cli.app` puts the subcommands of :mod:`arena.cli.commands` together."""
