"""``arena play A vs B``: matches between two players, with a live score, a table, JSON and video."""

from __future__ import annotations

import traceback
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, NoReturn

import typer
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from agents.entrants import AtariCPU, Entrant, resolve
from agents.scripted.human import HumanPlayer
from agents.spec import parse_spec
from arena.cli.commands.common import (
    DEFAULT_RESULTS,
    FAILED_EXIT_CODE,
    ActTimeoutOption,
    JsonOption,
    MatchTimeoutOption,
    OverwriteOption,
    SeedOption,
    check_distinct,
    check_limits,
    check_output,
    console,
    error_console,
    fail,
    printable,
    require_positive,
    reserve_stdout,
    rule_options,
    user_errors,
    write_json_output,
)
from arena.cli.commands.serve import HostOption, PortOption, say
from tournaments.play.openings import TOURNAMENT as TOURNAMENT_OPENINGS
from tournaments.play.players import DEFAULT_ACT_TIMEOUT_S, PlayerError
from tournaments.results.sprt import SPRT, wins_draws_losses

if TYPE_CHECKING:
    from tournaments.play.match import GameResult, MatchResult
    from tournaments.play.rules import GameRules


@rule_options(default_openings=TOURNAMENT_OPENINGS)
def play(
    first: Annotated[str, typer.Argument(help="Player spec for the right (green) paddle, e.g. mprl(h_y=6).")],
    vs: Annotated[str, typer.Argument(metavar="vs", help="The word 'vs'.")],
    second: Annotated[str, typer.Argument(help="Player spec for the left (orange) paddle; 'cpu' for the Atari.")],
    games: Annotated[
        int, typer.Option(help="Games (episodes to --points) to play; with --sprt, at most; 1-100000.")
    ] = 1,
    seed: SeedOption = 0,
    learn: Annotated[bool, typer.Option(help="Let learning players learn during the match.")] = False,
    json_path: JsonOption = None,
    video: Annotated[Path | None, typer.Option(help="Record the match to this MP4 file.")] = None,
    overwrite: OverwriteOption = False,
    sprt: Annotated[
        str | None,
        typer.Option(help="Stop once a sequential test decides, e.g. elo0=0,elo1=50,alpha=0.05,beta=0.05."),
    ] = None,
    act_timeout: ActTimeoutOption = DEFAULT_ACT_TIMEOUT_S,
    match_timeout: MatchTimeoutOption = 0.0,
    debug: Annotated[bool, typer.Option(help="Show the traceback of a player that breaks the match.")] = False,
    serve: Annotated[
        bool, typer.Option("--serve", help="Play it live on the page of `arena serve` (always with a human).")
    ] = False,
    db: Annotated[
        Path, typer.Option(help="With --serve: the results file the page shows and stores a human's games in.")
    ] = DEFAULT_RESULTS,
    host: HostOption = "127.0.0.1",
    port: PortOption = 8000,
    *,
    rules: GameRules,
) -> None:
    """Play GAMES games of Pong between two players and print the score of each.

    Each game starts from its own opening (--openings: no-op starts by default; none for the paper's
    power-on position, where a deterministic pair plays the same game every time).

    A player that breaks the match (an action outside the action space, an exception in act(), more than
    --act-timeout in one call, a match over --match-timeout) ends it: one line naming the player, the step and
    the value, exit code 1.

    With --sprt the match stops as soon as the sequential probability ratio test decides whether the right
    player's Elo advantage is elo1 (H1) rather than elo0 (H0); the LLR and the games used are printed.

    With a `human` (you: the arrow keys or W/S on the page) or --serve the match is played on the page of
    `arena serve` at the game's speed, from the address printed; a match with a human is stored in --db.

    Examples: arena play mprl vs cpu --games 3 --seed 1 --json out.json
              arena play tracker vs random --games 100 --sprt elo0=0,elo1=50,alpha=0.05,beta=0.05
              arena play human vs mprl --points 5
    """
    if vs != "vs":
        fail(f"expected 'A vs B', got {first!r} {vs!r} {second!r}")
    require_positive(games=games)
    with user_errors():
        human = HumanPlayer.name in (parse_spec(first).name, parse_spec(second).name)
    if serve or human:
        given = [name for name, value in (("--json", json_path), ("--video", video), ("--sprt", sprt),
                                          ("--learn", learn)) if value]  # fmt: skip
        if given:
            fail(f"a match on the page (--serve, or with a human) takes no {', '.join(given)}")
        _serve(first, second, games, seed, rules, db, host, port)
        return
    limits = check_limits(act_timeout=act_timeout, match_timeout=match_timeout)
    _check_files(json_path, video, overwrite)
    with user_errors():
        test = SPRT.parse(sprt) if sprt is not None else None
        right, left = _seats(resolve(first), resolve(second))
        stop = _sequential_stop(test) if test is not None else None
        try:
            match = _play_with_progress(right, left, games, seed, rules, learn, video, stop, limits)
        except PlayerError as error:
            _player_failed(error, debug)
    _show(match, test, json_path)


def _serve(first: str, second: str, games: int, seed: int, rules: GameRules, db: Path, host: str, port: int) -> None:
    """The match live on the page (:mod:`tournaments.web`), until Ctrl-C."""
    from tournaments.web.app import ServeSettings
    from tournaments.web.server import run

    with user_errors():
        right, left = _seats(resolve(first), resolve(second))
        run(ServeSettings(db, rules), host, port, say, match=(right.spec, left.spec, games, seed))


def _check_files(json_path: Path | None, video: Path | None, overwrite: bool) -> None:
    """Make sure the outputs can be written and are two files; status lines leave standard output to
    ``--json -``."""
    check_output(json_path, overwrite, stdout=True)
    check_output(video, overwrite)
    check_distinct({"--json": json_path, "--video": video})
    reserve_stdout(json_path)


def _seats(first: Entrant, second: Entrant) -> tuple[Entrant, Entrant]:
    """The right and the left player: the Atari CPU always plays the left paddle, and never itself."""
    if isinstance(first, AtariCPU) and isinstance(second, AtariCPU):
        fail("the Atari CPU cannot play itself; give one learning or scripted player")
    if isinstance(first, AtariCPU):
        console.print("[dim]the Atari CPU always plays the left paddle: sides swapped[/]")
        return second, first
    return first, second


def _player_failed(error: PlayerError, debug: bool) -> NoReturn:
    """One line naming the player that broke the match (with ``debug``, its traceback first); exit code 1."""
    if debug and error.__cause__ is not None:
        error_console.print("".join(traceback.format_exception(error.__cause__)), markup=False, highlight=False)
    error_console.print(f"[bold red]error:[/] {escape(printable(str(error)))}", highlight=False, soft_wrap=True)
    raise typer.Exit(FAILED_EXIT_CODE) from None


def _show(match: MatchResult, test: SPRT | None, json_path: Path | None) -> None:
    """The match's table, the test's outcome, and the ``--json`` document."""
    from tournaments.reports.tables import results_table

    console.print(results_table(match))
    document: dict[str, Any] = {"match": match.to_dict()}
    if test is not None:
        document["sprt"] = _report_sprt(test, match)
    write_json_output(json_path, document)


def _sequential_stop(test: SPRT) -> Callable[[list[GameResult]], bool]:
    """The stop of a match under ``test``: true once the games played so far let it decide."""

    def stop(played: list[GameResult]) -> bool:
        return test.decision(*wins_draws_losses([game.game_reward("right") for game in played])) is not None

    return stop


def _report_sprt(test: SPRT, match: MatchResult) -> dict[str, Any]:
    """Print the test's outcome; its JSON."""
    counts = wins_draws_losses([game.game_reward("right") for game in match.games])
    llr, (lower, upper), decision = test.llr(*counts), test.bounds, test.decision(*counts)
    verdict = {"H1": f"H1 accepted (elo {test.elo1:g})", "H0": f"H0 accepted (elo {test.elo0:g})"}.get(
        decision or "", "undecided (raise --games to go on)"
    )
    console.print(
        f"SPRT elo0={test.elo0:g} elo1={test.elo1:g} alpha={test.alpha:g} beta={test.beta:g}: LLR {llr:+.2f} "
        f"in [{lower:.2f}, {upper:.2f}] after {len(match.games)} games (W-D-L {'-'.join(map(str, counts))}): "
        f"{verdict}",
        soft_wrap=True,
        highlight=False,
    )
    return {**asdict(test), "llr": llr, "bounds": [lower, upper], "games": len(match.games), "decision": decision}


def _play_with_progress(
    right: Entrant,
    left: Entrant,
    games: int,
    seed: int,
    rules: GameRules,
    learn: bool,
    video: Path | None,
    stop: Callable[[list[GameResult]], bool] | None,
    limits: dict[str, float | None],
) -> MatchResult:
    from tournaments.play.match import MatchHooks, play_match
    from tournaments.reports.video import VideoRecorder

    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    recorder = VideoRecorder(video) if video is not None else None
    with Progress(*columns, console=console, transient=True) as progress:
        task = progress.add_task("game 1", total=games)
        game_index = [1]

        def on_step(info: dict[str, Any]) -> None:
            score = f"{escape(right.spec)} {info['points']} - {info['opponent_points']} {escape(left.spec)}"
            progress.update(task, description=f"game {game_index[0]}: {score}")

        def on_game(index: int, _result: object) -> None:
            game_index[0] = index + 2
            progress.advance(task)

        with recorder if recorder is not None else nullcontext():  # a video only of a match played whole
            hooks = MatchHooks(on_game, recorder, on_step, stop)
            return play_match(right, left, games, seed, rules, learn=learn, hooks=hooks, **limits)
