"""``arena play A vs B``: matches between two players, with a live score, a table, JSON and video."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from agents.spec import parse_spec
from arena.cli.commands.common import check_output, console, fail, require_positive, user_errors
from arena.core.files import write_json
from arena.worlds.pong.scoreboard import DEFAULT_MAX_STEPS
from tournaments.play.envs import is_cpu
from tournaments.play.match import MatchResult, play_match
from tournaments.reports.tables import results_table
from tournaments.reports.video import VideoRecorder


def play(
    first: Annotated[str, typer.Argument(help="Player spec for the right (green) paddle, e.g. mprl(h_y=6).")],
    vs: Annotated[str, typer.Argument(metavar="vs", help="The word 'vs'.")],
    second: Annotated[str, typer.Argument(help="Player spec for the left (orange) paddle; 'cpu' for the Atari.")],
    games: Annotated[int, typer.Option(help="Games (episodes to --points) to play.")] = 1,
    seed: Annotated[int, typer.Option(help="Match seed; the same seed gives the same result.")] = 0,
    points: Annotated[int, typer.Option(help="Points that win a game (21 in Atari Pong).")] = 21,
    max_steps: Annotated[int, typer.Option(help="Step cap that truncates a game.")] = DEFAULT_MAX_STEPS,
    learn: Annotated[bool, typer.Option(help="Let learning players learn during the match.")] = False,
    json_path: Annotated[Path | None, typer.Option("--json", help="Write the results as JSON here.")] = None,
    video: Annotated[Path | None, typer.Option(help="Record the match to this MP4 file.")] = None,
    overwrite: Annotated[bool, typer.Option(help="Replace existing --json/--video files.")] = False,
) -> None:
    """Play GAMES games of Pong between two players and print the score of each.

    Example: arena play mprl vs cpu --games 3 --seed 1 --json out.json
    """
    if vs != "vs":
        fail(f"expected 'A vs B', got {first!r} {vs!r} {second!r}")
    require_positive(games=games, points=points, max_steps=max_steps)
    check_output(json_path, overwrite)
    check_output(video, overwrite)
    with user_errors():
        for spec in (first, second):
            parse_spec(spec)
        if is_cpu(first) and is_cpu(second):
            fail("the Atari CPU cannot play itself; give one learning or scripted player")
        if is_cpu(first):
            console.print("[dim]the Atari CPU always plays the left paddle: sides swapped[/]")
            first, second = second, first
        match = _play_with_progress(first, second, games, seed, points, max_steps, learn, video)
    console.print(results_table(match))
    if json_path is not None:
        write_json(json_path, {"match": match.to_dict()})
        console.print(f"results written to {json_path}")


def _play_with_progress(
    right: str, left: str, games: int, seed: int, points: int, max_steps: int, learn: bool, video: Path | None
) -> MatchResult:
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    recorder = VideoRecorder(video) if video is not None else None
    with Progress(*columns, console=console, transient=True) as progress:
        task = progress.add_task("game 1", total=games)
        game_index = [1]

        def on_step(info: dict[str, Any]) -> None:
            progress.update(
                task, description=f"game {game_index[0]}: {right} {info['points']} - {info['opponent_points']} {left}"
            )

        def on_game(index: int, _result: object) -> None:
            game_index[0] = index + 2
            progress.advance(task)

        try:
            return play_match(
                right,
                left,
                games,
                seed,
                points_to_win=points,
                max_steps=max_steps,
                learn=learn,
                on_game=on_game,
                on_frame=recorder,
                on_step=on_step,
            )
        finally:
            if recorder is not None:
                recorder.close()
