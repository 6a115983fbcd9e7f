"""``arena serve [FILE]``: the arena in the browser (standings, replays, live matches, a human player)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from arena.cli.commands.common import DEFAULT_RESULTS, console, rule_options, user_errors
from tournaments.play.openings import TOURNAMENT as TOURNAMENT_OPENINGS

if TYPE_CHECKING:
    from tournaments.play.rules import GameRules

HostOption = Annotated[
    str, typer.Option(help="Address to listen on; any but this machine's loopback needs the token printed at start.")
]
PortOption = Annotated[int, typer.Option(help="Port to listen on (0: a free one).", min=0, max=65535)]


def say(line: str) -> None:
    console.print(line, soft_wrap=True, highlight=False, markup=False)


@rule_options(default_openings=TOURNAMENT_OPENINGS)
def serve(
    db: Annotated[
        Path, typer.Argument(help="Results file to show and to store human games in (default: arena-results.sqlite).")
    ] = DEFAULT_RESULTS,
    host: HostOption = "127.0.0.1",
    port: PortOption = 8000,
    *,
    rules: GameRules,
) -> None:
    """Serve a page of the results file's standings (following it while a tournament writes it), its games
    replayed, and live matches between any two players, `human` (the arrow keys or W/S) among them.

    The game rules are those of matches started from the page, which sets their points.

    Example: arena serve league.db --port 8080
    """
    from tournaments.web.app import ServeSettings
    from tournaments.web.server import run

    with user_errors():
        run(ServeSettings(db, rules), host, port, say)
