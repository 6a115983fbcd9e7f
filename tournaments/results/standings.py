"""A tournament's standings and head-to-head table, tallied from its stored matches: Bradley–Terry
ratings (:mod:`tournaments.results.ratings`) and mean game rewards with bootstrap intervals."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tournaments.play.match import GameResult
from tournaments.results.ratings import Outcome, Rating, bradley_terry
from tournaments.results.records import MatchRecord
from tournaments.results.statistics import bootstrap_mean_interval
from tournaments.results.store import StoredTournament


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


def _mean_stats(games: list[dict[str, float]]) -> dict[str, float]:
    keys = sorted({key for game in games for key in game})
    return {key: float(np.mean([game[key] for game in games if key in game])) for key in keys}


def tally(tournament: StoredTournament, matches: list[MatchRecord], scheduled: int) -> Report:
    """Standings and head-to-head results of a tournament's stored matches, ``scheduled`` in all (failed ones
    count for nothing); intervals are seeded with the tournament seed, so a report is reproducible."""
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
            *bootstrap_mean_interval(totals[player].rewards, seed),
            _mean_stats(stats[player]),
        )
        for player in players
    ]
    standings.sort(key=lambda standing: (np.isnan(standing.rating.rating), -standing.rating.rating))
    return Report(tournament, standings, pairs, matches, scheduled)
