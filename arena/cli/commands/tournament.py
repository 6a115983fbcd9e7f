"""``arena tournament``: a round robin of any players, stored match by match, resumable, rated."""

from __future__ import annotations

from collections import deque
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.console import Group
from rich.live import Live
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn
from rich.table import Table
from rich.text import Text

from agents.spec import split_specs
from arena.cli.commands.common import (
    DEFAULT_RESULTS,
    DEFAULT_WORKERS,
    FAILED_EXIT_CODE,
    ActTimeoutOption,
    AddressOption,
    BackendOption,
    MatchTimeoutOption,
    SeedOption,
    Tally,
    WorkersOption,
    check_limits,
    console,
    fail,
    printable,
    require_positive,
    resumable,
    rule_options,
    user_errors,
)
from arena.cli.commands.results import ReportOutputs, report_options
from tournaments.play.openings import TOURNAMENT as TOURNAMENT_OPENINGS
from tournaments.play.players import DEFAULT_ACT_TIMEOUT_S

if TYPE_CHECKING:
    from tournaments.competitions.executors import Executor
    from tournaments.play.rules import GameRules
    from tournaments.results.configs import TournamentConfig, TrainingConfig
    from tournaments.results.records import MatchRecord
    from tournaments.results.standings import Report
    from tournaments.results.store import StoredTournament

LATEST = 5  # results shown in the live view


def _summary(match: MatchRecord) -> tuple[Text | str, str]:
    """A finished match's W-D-L and points, from the right player's view."""
    if match.error is not None:
        return Text("failed", style="red"), ""
    rewards = [game.game_reward("right") for game in match.games]
    record = f"{sum(r > 0 for r in rewards)}-{sum(r == 0 for r in rewards)}-{sum(r < 0 for r in rewards)}"
    points = f"{sum(g.points['right'] for g in match.games)}-{sum(g.points['left'] for g in match.games)}"
    return record, points


class LiveView:
    """While the tournament runs: matches done/total with an ETA, the latest results and, every
    ``rating_interval`` finished matches, the standings so far, live on a terminal (cleared at the end);
    elsewhere (a log file, CI) one line per finished match and one line of standings."""

    def __init__(self, db: Path, rating_interval: int = 0) -> None:
        self.db, self.rating_interval = db, rating_interval
        self.tournament: StoredTournament | None = None
        self.standings: Table | None = None
        self.played = 0
        self.progress = Progress(
            TextColumn("matches"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), TextColumn("ETA"),
            TimeRemainingColumn(), console=console,
        )  # fmt: skip
        self.task = self.progress.add_task("matches", total=None)
        self.latest: deque[MatchRecord] = deque(maxlen=LATEST)
        self.live = Live(self._render(), console=console, refresh_per_second=4, transient=True)

    def _render(self) -> Group:
        table = Table(title="latest results", title_justify="left")
        for column in ("right", "left", "W-D-L (right)", "points", "wall s"):
            table.add_column(column)
        for match in self.latest:
            table.add_row(Text(match.right), Text(match.left), *_summary(match), f"{match.wall_s:.1f}")
        return Group(self.progress, table, *([self.standings] if self.standings is not None else []))

    def started(self, tournament: StoredTournament, done: int, total: int) -> None:
        if done:
            message = f"resuming tournament {tournament.id} in {self.db}: {done} of {total} matches already played"
        else:
            message = f"tournament {tournament.id} in {self.db}: {total} match{'es' if total != 1 else ''}"
        console.print(message, soft_wrap=True, highlight=False, markup=False)
        self.tournament = tournament
        self.progress.update(self.task, total=total, completed=done)
        if console.is_terminal:
            self.live.start()  # only now: a refused --db prints its one line and nothing else

    def finished(self, match: MatchRecord) -> None:
        from tournaments.competitions.roundrobin import load_report
        from tournaments.reports.tables import number_text, standings_table

        self.latest.append(match)
        self.progress.advance(self.task)
        self.played += 1
        rate = self.rating_interval and self.played % self.rating_interval == 0 and self.tournament is not None
        report = load_report(self.db, self.tournament.id) if rate and self.tournament is not None else None
        if console.is_terminal:
            if report is not None:
                self.standings = standings_table(report)
            self.live.update(self._render())
            return
        task = self.progress.tasks[0]
        record, points = _summary(match) if match.error is None else ("failed:", printable(match.cause))
        console.print(
            f"[{task.completed:.0f}/{task.total:.0f}] {match.right} (right) vs {match.left} (left): {record} {points}"
            f" in {match.wall_s:.1f} s",
            highlight=False,
            soft_wrap=True,
            markup=False,
        )
        if report is not None:
            ranking = ", ".join(
                f"{rank}. {standing.player} {number_text(standing.rating.rating, '+.0f')}"
                for rank, standing in enumerate(report.standings, start=1)
            )
            summary = f"standings after {len(report.matches)}/{report.scheduled} matches: {ranking}"
            console.print(summary, soft_wrap=True, highlight=False, markup=False)


def _training_started(player: str, config: TrainingConfig, stored: int) -> None:
    going_on = f" (going on from episode {stored})" if stored else ""
    message = f"training {player}: {config.episodes} episodes vs {config.opponent}{going_on}"
    console.print(message, soft_wrap=True, highlight=False, markup=False)


@rule_options(default_openings=TOURNAMENT_OPENINGS)
@report_options
def tournament(
    agents: Annotated[str, typer.Option(help="Comma-separated player specs, e.g. 'mprl,dqn@runs/dqn.pt,tracker,cpu'.")],
    gauntlet: Annotated[
        str | None, typer.Option(help="A gauntlet: this player against each of --agents (no other pairs).")
    ] = None,
    db: Annotated[
        Path, typer.Option(help="SQLite results file: created, or resumed if it holds this tournament's config.")
    ] = DEFAULT_RESULTS,
    games: Annotated[
        int, typer.Option(help="Games per side of every pair (a pair with cpu: 2×GAMES, cpu left); 1-100000.")
    ] = 2,
    seed: SeedOption = 0,
    workers: WorkersOption = DEFAULT_WORKERS,
    backend: BackendOption = "local",
    address: AddressOption = None,
    learn: Annotated[
        bool, typer.Option("--learn/--frozen", help="Let learning players learn within each match (frozen: never).")
    ] = False,
    new: Annotated[
        bool, typer.Option(help="Play this config again as a new tournament in --db; earlier ones are kept.")
    ] = False,
    rating_interval: Annotated[
        int, typer.Option(help="Show the standings so far every N finished matches (0: only at the end).")
    ] = 5,
    train: Annotated[
        int, typer.Option(help="First let every learning player learn this many episodes (stored, resumable); 0: none.")
    ] = 0,
    train_vs: Annotated[
        str, typer.Option(help="Whom --train learns against: cpu, or pool (the other players, both sides).")
    ] = "cpu",
    act_timeout: ActTimeoutOption = DEFAULT_ACT_TIMEOUT_S,
    match_timeout: MatchTimeoutOption = 0.0,
    *,
    rules: GameRules,
    outputs: ReportOutputs,
) -> None:
    """Play a round robin: every pair of players meets in GAMES games on each side, each match stored when it ends.

    Rerunning the same command resumes: finished matches are skipped, the rest are played.

    Every game starts from its own opening (--openings, no-op starts by default) and both sides of a pairing
    play each opening: a game pair. Ratings and intervals count distinct games and resample game pairs.

    Players are frozen by default: each match builds them afresh from their specs (and checkpoints), so a result never
    depends on the schedule. With --learn, learning players learn within each match only; it is discarded at its end.

    One results file (arena-results.sqlite here by default) holds many tournaments, each keyed by its config:
    another config adds a tournament beside the others, --new plays the same config again as a new one
    (`arena results --tournament N` shows any of them). Exits with 1, naming them, if any match failed.

    With --train N, every learning player first learns N episodes from scratch (against the CPU, or the pool of
    the other players with --train-vs pool), stored in --db; the frozen round robin then plays the trained players.

    Examples: arena tournament --agents mprl,mpc,ql
              arena tournament --agents mprl,mpc,ql --train 50
              arena tournament --gauntlet mprl --agents mpc,ql,dqn,cpu
              arena tournament --agents mprl,dqn@runs/dqn.pt,tracker,cpu --games 5 --db league.db
    """
    from tournaments.competitions.executors import make_executor
    from tournaments.competitions.roundrobin import load_report
    from tournaments.results.configs import TournamentConfig

    require_positive(games=games, workers=workers)
    limits = check_limits(act_timeout=act_timeout, match_timeout=match_timeout)
    _check_counts(train, rating_interval)
    outputs.check(db, "--db")
    with user_errors():
        players = _players(db, agents, gauntlet, train, train_vs, seed, rules)
        executor = make_executor(backend, workers, address)
        config = TournamentConfig(players, games, seed, rules, learn, players[0] if gauntlet else None)
        stored = _play(db, config, executor, new, rating_interval, limits)
        report = load_report(db, stored.id)
    _show(report, outputs, db)


def _check_counts(train: int, rating_interval: int) -> None:
    """Refuse a negative --train or --rating-interval (0 is none of it)."""
    if train < 0:
        fail(f"--train must be 0 (no training) or more episodes, got {train}")
    if rating_interval < 0:
        fail(f"--rating-interval must be 0 (only at the end) or more, got {rating_interval}")


def _players(
    db: Path, agents: str, gauntlet: str | None, train: int, train_vs: str, seed: int, rules: GameRules
) -> tuple[str, ...]:
    """The players (the gauntlet's first), each learning player trained --train episodes first if asked."""
    from tournaments.competitions.entrants import train_entrants
    from tournaments.competitions.schedule import canonical_players

    players = canonical_players(([gauntlet] if gauntlet is not None else []) + split_specs(agents))
    if train:
        players = train_entrants(db, players, train, train_vs, seed, rules, _training_started)
    return players


def _play(
    db: Path,
    config: TournamentConfig,
    executor: Executor,
    new: bool,
    rating_interval: int,
    limits: dict[str, float | None],
) -> StoredTournament:
    """Play the matches of ``config`` that ``db`` does not hold yet, shown live as they end."""
    from tournaments.competitions.roundrobin import run_tournament

    view, tally = LiveView(db, rating_interval), Tally("matches")

    def started(tournament: StoredTournament, done: int, total: int) -> None:
        tally.started(done, total)
        view.started(tournament, done, total)

    def finished(match: MatchRecord) -> None:
        tally.one_more()
        view.finished(match)

    try:
        with resumable(tally, db):
            return run_tournament(db, config, executor, new, started, finished, **limits)
    finally:
        view.live.stop()


def _show(report: Report, outputs: ReportOutputs, db: Path) -> None:
    """The tables and the --json/--csv files; exit code 1, naming them, if any match failed."""
    outputs.print(report)
    outputs.write(report)
    if report.failed:
        console.print(
            f"[red]{len(report.failed)} match(es) failed[/]: tracebacks in {escape(str(db))}, table match",
            soft_wrap=True,
        )
        raise typer.Exit(FAILED_EXIT_CODE)
