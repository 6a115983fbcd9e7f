"""A round-robin tournament: run it (resuming whatever a results file already holds) and tally it.

:func:`run_tournament` is the one entry point (``arena tournament`` and batch runs call it): it
schedules every match (:mod:`tournaments.competitions.schedule`), skips those the results file already has,
plays the rest (longest first) on (:mod:`tournaments.competitions.executors`) and commits each as it finishes
(:mod:`tournaments.results.store`). :func:`tally` turns stored matches into standings, with Bradley–Terry
ratings (:mod:`tournaments.results.ratings`), and a head-to-head table.

Learning (``config.learn``): by default players are frozen (loaded from their spec's checkpoint, or
with their defaults), so every match result is independent of the schedule. With ``learn`` every
learning player learns from every transition of its own match, starting afresh from its checkpoint
in each match; what it learned is not saved and never carried into another match.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.stats import bootstrap

from tournaments.competitions.executors import Executor
from tournaments.competitions.schedule import TournamentConfig, schedule
from tournaments.play.match import GameResult
from tournaments.results.ratings import CONFIDENCE, RESAMPLES, Outcome, Rating, bradley_terry
from tournaments.results.store import MatchRecord, ResultStore, StoredTournament

StartCallback = Callable[[StoredTournament, int, int], None]  # (tournament, matches already done, total)
MatchCallback = Callable[[MatchRecord], None]


def run_tournament(
    db: str | Path,
    config: TournamentConfig,
    executor: Executor,
    new: bool = False,
    on_start: StartCallback | None = None,
    on_match: MatchCallback | None = None,
) -> StoredTournament:
    """Play (or finish) ``config``'s tournament and store it in ``db``; ``new`` starts another
    tournament in the file instead of resuming the latest one with the same config."""
    with ResultStore(db) as store:
        tournament = store.start(config, new)
        tasks = schedule(config)
        finished = {match.key for match in store.matches(tournament.id)}
        if on_start is not None:
            on_start(tournament, len(finished), len(tasks))
        todo = sorted((task for task in tasks if task.key not in finished), key=lambda task: -task.games)
        for record in executor.run(todo):  # longest matches first: no worker idles at the end behind one
            store.record(tournament.id, record)
            if on_match is not None:
                on_match(record)
    return tournament


@dataclass
class Tally:
    """Games from one player's point of view: against everyone (a standing) or one opponent."""

    wins: int = 0
    draws: int = 0
    losses: int = 0
    points_for: int = 0
    points_against: int = 0
    rewards: list[int] = field(default_factory=list)  # game rewards: own minus opponent points

    def add(self, own: int, other: int) -> None:
        self.wins += own > other
        self.draws += own == other
        self.losses += own < other
        self.points_for += own
        self.points_against += other
        self.rewards.append(own - other)

    @property
    def record(self) -> str:
        return f"{self.wins}-{self.draws}-{self.losses}"


@dataclass
class Standing:
    """A player's line in the standings table."""

    player: str
    rating: Rating
    tally: Tally
    mean_reward: float
    reward_low: float  # 95 % bootstrap interval of the mean game reward (NaN with < 2 games)
    reward_high: float
    stats: dict[str, float]  # the player's per-game statistics (e.g. MPRL's MPC share), averaged


@dataclass
class Report:
    """A tournament's results so far."""

    tournament: StoredTournament
    standings: list[Standing]  # best rating first, players without games last
    head_to_head: dict[tuple[str, str], Tally]  # (player, opponent) -> the player's games against it
    matches: list[MatchRecord]
    scheduled: int

    @property
    def failed(self) -> list[MatchRecord]:
        return [match for match in self.matches if match.error is not None]


def _outcome(right: str, left: str, game: GameResult) -> Outcome:
    reward = game.game_reward("right")
    return Outcome(right, left, 1.0 if reward > 0 else 0.5 if reward == 0 else 0.0)


def _mean_interval(rewards: list[int], seed: int) -> tuple[float, float]:
    if len(rewards) < 2:
        return np.nan, np.nan
    interval = bootstrap(
        (np.array(rewards, dtype=float),),
        np.mean,
        n_resamples=RESAMPLES,
        confidence_level=CONFIDENCE,
        method="percentile",
        rng=np.random.default_rng(seed),
    ).confidence_interval
    return float(interval.low), float(interval.high)


def _mean_stats(games: list[dict[str, float]]) -> dict[str, float]:
    keys = sorted({key for game in games for key in game})
    return {key: float(np.mean([game[key] for game in games if key in game])) for key in keys}


def tally(tournament: StoredTournament, matches: list[MatchRecord]) -> Report:
    """Standings and head-to-head results of a tournament's stored matches (failed ones count for
    nothing); intervals are seeded with the tournament seed, so a report is reproducible."""
    players = list(tournament.config.players)
    totals = {player: Tally() for player in players}
    pairs = {(a, b): Tally() for a in players for b in players if a != b}
    stats: dict[str, list[dict[str, float]]] = {player: [] for player in players}
    outcomes: list[Outcome] = []
    for match in matches:
        for game in match.games:
            outcomes.append(_outcome(match.right, match.left, game))
            for side, player, opponent in (("right", match.right, match.left), ("left", match.left, match.right)):
                own, other = game.points[side], game.points["left" if side == "right" else "right"]
                totals[player].add(own, other)
                pairs[player, opponent].add(own, other)
                if side in game.stats:
                    stats[player].append(game.stats[side])
    seed = tournament.config.seed
    ratings = bradley_terry(players, outcomes, seed)
    standings = [
        Standing(
            player,
            ratings[player],
            totals[player],
            float(np.mean(totals[player].rewards)) if totals[player].rewards else np.nan,
            *_mean_interval(totals[player].rewards, seed),
            _mean_stats(stats[player]),
        )
        for player in players
    ]
    standings.sort(key=lambda standing: (np.isnan(standing.rating.rating), -standing.rating.rating))
    return Report(tournament, standings, pairs, matches, len(schedule(tournament.config)))


def load_report(db: str | Path, tournament_id: int | None = None) -> Report:
    """The report of a stored tournament (the latest in the file by default), read without writing."""
    with ResultStore(db, readonly=True) as store:
        tournament = store.tournament(tournament_id)
        return tally(tournament, store.matches(tournament.id))
