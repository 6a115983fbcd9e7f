"""The ``arena`` command line (Typer + Rich). Each subcommand lives in its own module under
:mod:`arena.cli.commands`; bad input prints one line and exits with code 2 (:mod:`arena.cli.commands.common`).

A subcommand's module imports Typer, Rich and the constants its options show; what the command runs (the
worlds, the players, the statistics, the plots, the batch schema) it imports when it runs, so that
``arena --help`` and ``arena --version`` load none of it (``tests/test_cli_startup.py``)."""

from __future__ import annotations

import atexit
import logging
import os
import sys
import warnings
from contextlib import suppress
from typing import Annotated, NoReturn

import typer

from arena import __version__
from arena.cli.commands.agents import agents
from arena.cli.commands.batch import batch
from arena.cli.commands.common import one_line_errors, start_command
from arena.cli.commands.experiment import experiment
from arena.cli.commands.pendulum import pendulum
from arena.cli.commands.play import play
from arena.cli.commands.replay import replay_command
from arena.cli.commands.results import results
from arena.cli.commands.serve import serve
from arena.cli.commands.tournament import tournament
from arena.cli.commands.train import train_command
from arena.core.processes import end_forks, threads_left
from arena.core.signals import raise_on_signals

# TorchRL logs every replay buffer it allocates at INFO; the CLI's own output says what runs.
logging.getLogger("torchrl").setLevel(logging.WARNING)
# A warning is one line, as an error is (a skipped plugin: agents.registry.PluginWarning).
warnings.formatwarning = lambda message, category, *_: f"warning: {message}\n"

app = typer.Typer(
    name="arena",
    help="MPRL Arena: MPC-augmented Q-learning and friends playing Atari Pong and balancing a pendulum.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"arena {__version__}")
        raise typer.Exit()


@app.callback()
def main(
    version: Annotated[
        bool, typer.Option("--version", callback=_version, is_eager=True, help="Print the version and exit.")
    ] = False,
) -> None:
    """MPRL Arena: MPC-augmented Q-learning and friends playing Atari Pong and balancing a pendulum."""
    start_command()  # status lines to stdout unless this command sends an output there (--json -)
    raise_on_signals()  # SIGINT, SIGTERM, SIGHUP: one policy for every command (arena.core.signals)


app.command()(play)
app.command()(agents)
app.command()(tournament)
app.command()(results)
app.command("replay")(replay_command)
app.command()(batch)
app.command()(pendulum)
app.command("train")(train_command)
app.command()(experiment)
app.command()(serve)

for _registered in app.registered_commands:  # every command, whatever it forgets to catch: one line, exit 2
    _registered.callback = one_line_errors(_registered.callback)


def run() -> NoReturn:
    """``arena``: the app, then the command ends with its work: the forks of this process its players left
    running are killed (:func:`~arena.core.processes.end_forks`), and threads they left running are not
    waited for (the exit handlers run, then the process exits with the command's code)."""
    try:
        app()
    except SystemExit as done:
        code = done.code if isinstance(done.code, int) else 0 if done.code is None else 1
    else:
        code = 0
    end_forks()
    left = threads_left()
    if left:
        names = ", ".join(thread.name for thread in left)
        message = f"{len(left)} thread(s) a player started still run ({names}); the command ends without them"
        warnings.warn(message, stacklevel=1)
        atexit._run_exitfuncs()  # what an exit runs, but for waiting for those threads
        for stream in (sys.stdout, sys.stderr):
            with suppress(OSError, ValueError):
                stream.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    run()
