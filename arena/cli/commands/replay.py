"""``arena replay [FILE] [GAME]``: list a stored tournament's games, or play one again from its stored
opening (optionally recording it) and check that it is the stored game."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.table import Table
from rich.text import Text

from arena.cli.commands.common import (
    DEFAULT_RESULTS,
    FAILED_EXIT_CODE,
    OverwriteOption,
    check_distinct,
    check_output,
    console,
    user_errors,
)

if TYPE_CHECKING:
    from tournaments.competitions.replay import StoredGame
    from tournaments.results.records import MatchRecord


def replay_command(
    db: Annotated[Path, typer.Argument(help="Results file (default: arena-results.sqlite here).")] = DEFAULT_RESULTS,
    game: Annotated[str | None, typer.Argument(help="MATCH/GAME to replay, as listed without it (e.g. 3/1).")] = None,
    tournament: Annotated[int | None, typer.Option(help="Which tournament of the file (default: the latest).")] = None,
    video: Annotated[Path | None, typer.Option(help="Record the replay to this MP4 file.")] = None,
    overwrite: OverwriteOption = False,
) -> None:
    """Without GAME, list the tournament's games; with it, play that game again from its stored opening.

    Exits with 1 if the replay is not the stored game (same points and steps).

    Example: arena replay league.db 3/1 --video game.mp4
    """
    from tournaments.competitions.replay import find_game, with_human_actions
    from tournaments.results.store import ResultStore

    check_output(video, overwrite)
    check_distinct({"the results file": db, "--video": video})
    with user_errors():
        with ResultStore(db, readonly=True) as store:
            stored_tournament = store.tournament(tournament)
            matches = store.matches(stored_tournament.id)
            if game is None:
                console.print(_games_table(stored_tournament.id, matches))
                return
            stored = with_human_actions(store, find_game(stored_tournament, matches, game))
        _replay(stored, game, video, db.parent)


def _games_table(tournament_id: int, matches: list[MatchRecord]) -> Table:
    """Every game of a tournament, as MATCH/GAME (what ``arena replay FILE GAME`` takes)."""
    table = Table(title=f"tournament {tournament_id}: games")
    for column in ("game", "right", "left", "points", "steps", "opening"):
        table.add_column(column)
    for number, match in enumerate(matches, start=1):
        for index, played in enumerate(match.games, start=1):
            points = f"{played.points['right']}-{played.points['left']}"
            table.add_row(f"{number}/{index}", Text(match.right), Text(match.left), points, str(played.steps),
                          Text(str(played.opening or "-")))  # fmt: skip
    return table


def _replay(stored: StoredGame, game: str, video: Path | None, folder: Path) -> None:
    """Play ``stored`` (labelled ``game``) again (recording it to ``video``) and say whether it is the stored
    game; exit code 1 if it is not. ``folder`` is the results file's, which the stored checkpoint paths are
    relative to."""
    from tournaments.competitions.replay import replay
    from tournaments.reports.video import VideoRecorder

    recorder = VideoRecorder(video) if video is not None else None
    try:
        again = replay(stored, folder, recorder)
    finally:
        if recorder is not None:
            recorder.close()
    was = stored.game
    same = (again.points, again.steps) == (was.points, was.steps)
    console.print(
        f"game {game}: {stored.match.right} {again.points['right']}-{again.points['left']} {stored.match.left} in "
        f"{again.steps} steps; stored {was.points['right']}-{was.points['left']} in {was.steps}: "
        f"{'the same game' if same else 'a different game'}",
        soft_wrap=True,
        highlight=False,
        markup=False,
    )
    if video is not None:
        console.print(f"video written to {video}", soft_wrap=True, highlight=False, markup=False)
    if not same:
        raise typer.Exit(FAILED_EXIT_CODE)
