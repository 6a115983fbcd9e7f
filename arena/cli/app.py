"""The ``arena`` command line (Typer + Rich). Each subcommand lives in its own module under
:mod:`arena.cli.commands`; bad input prints one line and exits with code 2 (:mod:`arena.cli.commands.common`).

A subcommand's module imports Typer, Rich and the constants its options show; what the command runs (the
worlds, the players, the statistics, the plots, the batch schema) it imports when it runs, so that
``arena --help`` and ``arena --version`` load none of it (``tests/test_cli_startup.py``)."""

from __future__ import annotations

import logging
import warnings
from typing import Annotated

import typer

from arena import __version__
from arena.cli.commands.agents import agents
from arena.cli.commands.batch import batch
from arena.cli.commands.common import console, one_line_errors
from arena.cli.commands.experiment import experiment
from arena.cli.commands.pendulum import pendulum
from arena.cli.commands.play import play
from arena.cli.commands.replay import replay_command
from arena.cli.commands.results import results
from arena.cli.commands.serve import serve
from arena.cli.commands.tournament import tournament
from arena.cli.commands.train import train_command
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
    console.stderr = False  # status lines go to stdout unless this command sends an output there (--json -)
    raise_on_signals()  # SIGINT and SIGTERM: one policy for every command (arena.core.signals)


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

if __name__ == "__main__":
    app()
