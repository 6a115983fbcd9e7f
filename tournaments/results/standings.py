"""A tournament's standings and head-to-head table, tallied from its stored matches: Bradley–Terry
ratings (:mod:`tournaments.results.ratings`) and mean game rewards with bootstrap intervals.

Statistics are over independent evidence, never over replays. Two games of a pairing with the same
fingerprint are one game played twice (a deterministic game from the same start), so only *distinct*
games count for ratings and means. With openings (:mod:`tournaments.play.openings`) both sides of a
pairing play opening ``i`` as game ``i`` of their matches: those two games are a *game pair*, and the
bootstrap intervals resample pairs (the pentanomial view of fastchess: a pair scores 0, ½, 1, 1½ or 2);
without openings each distinct game is its own unit. W-D-L and points count every game played. Units
are taken in a stable order (by pairing and game index), so a report does not depend on the order in
which matches finished."""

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
    mean_reward: float  # over units of evidence: a unit's mean game reward (see the module docstring)
    reward_low: float  # 95 % bootstrap interval of the mean game reward, over units (NaN with < 2)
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
    pairings: dict[tuple[str, str], Pairing] = field(default_factory=dict)  # (player, opponent), either order

    @property
    def failed(self) -> list[MatchRecord]:
        return [match for match in self.matches if match.error is not None]


def _outcome(right: str, left: str, game: GameResult) -> Outcome:
    reward = game.game_reward("right")
    return Outcome(right, left, 1.0 if reward > 0 else 0.5 if reward == 0 else 0.0)


def _mean_stats(games: list[dict[str, float]]) -> dict[str, float]:
    keys = sorted({key for game in games for key in game})
    return {key: float(np.mean([game[key] for game in games if key in game])) for key in keys}


@dataclass
class Pairing:
    """The evidence of one pairing: games played, distinct games, and the pentanomial counts of its game
    pairs from the first player's view (pairs scoring 0, ½, 1, 1½, 2; empty without openings)."""

    games: int = 0
    distinct: int = 0
    pentanomial: list[int] = field(default_factory=lambda: [0] * 5)


Played = tuple[str, str, GameResult]  # right, left, game


def evidence_units(matches: list[MatchRecord], paired: bool) -> list[list[Played]]:
    """The distinct games of ``matches`` grouped into units of independent evidence (see the module
    docstring), in a stable order."""
    distinct: dict[tuple[str, str, str], tuple[int, Played]] = {}
    for match in sorted(matches, key=lambda m: m.key):
        for index, game in enumerate(match.games):
            replay_key = game.fingerprint if game.fingerprint is not None else f"game {index}"
            distinct.setdefault((match.right, match.left, replay_key), (index, (match.right, match.left, game)))
    units: dict[tuple[object, ...], list[Played]] = {}
    for (right, left, replay_key), (index, played) in distinct.items():
        pair = tuple(sorted((right, left)))
        key = (*pair, index) if paired else (right, left, replay_key)
        units.setdefault(key, []).append(played)
    return [units[key] for key in sorted(units, key=str)]


def _pair_score(unit: list[Played], player: str) -> float:
    return sum(
        0.5 * (1 + np.sign(game.game_reward("right" if right == player else "left"))) for right, _left, game in unit
    )


def tally(tournament: StoredTournament, matches: list[MatchRecord], scheduled: int) -> Report:
    """Standings and head-to-head results of a tournament's stored matches, ``scheduled`` in all (failed ones
    count for nothing); intervals are seeded with the tournament seed, so a report is reproducible."""
    players = list(tournament.config.players)
    totals = {player: Tally() for player in players}
    pairs = {(a, b): Tally() for a in players for b in players if a != b}
    stats: dict[str, list[dict[str, float]]] = {player: [] for player in players}
    paired = tournament.config.rules.has_openings
    units = evidence_units(matches, paired)
    outcomes = [_outcome(right, left, game) for unit in units for right, left, game in unit]
    unit_ids = [number for number, unit in enumerate(units) for _ in unit]
    unit_rewards: dict[str, list[float]] = {player: [] for player in players}
    pairings: dict[tuple[str, str], Pairing] = {}
    for unit in units:
        first, second = sorted((unit[0][0], unit[0][1]))
        pairing = pairings.setdefault((first, second), Pairing())
        pairing.distinct += len(unit)
        if paired and len(unit) == 2:
            pairing.pentanomial[round(2 * _pair_score(unit, first))] += 1
        for player in (first, second):
            own = [game.game_reward("right" if right == player else "left") for right, _left, game in unit]
            unit_rewards[player].append(float(np.mean(own)))
    for match in matches:
        pairings.setdefault(tuple(sorted(match.key)), Pairing()).games += len(match.games)
        for game in match.games:
            for side, player, opponent in (("right", match.right, match.left), ("left", match.left, match.right)):
                own, other = game.points[side], game.points["left" if side == "right" else "right"]
                totals[player].add(own, other)
                pairs[player, opponent].add(own, other)
                if side in game.stats:
                    stats[player].append(game.stats[side])
    seed = tournament.config.seed
    ratings = bradley_terry(players, outcomes, seed, unit_ids)
    standings = [
        Standing(
            player,
            ratings[player],
            totals[player],
            float(np.mean(unit_rewards[player])) if unit_rewards[player] else np.nan,
            *bootstrap_mean_interval(unit_rewards[player], seed),
            _mean_stats(stats[player]),
        )
        for player in players
    ]
    standings.sort(key=lambda standing: (np.isnan(standing.rating.rating), -standing.rating.rating))
    return Report(tournament, standings, pairs, matches, scheduled, pairings)
