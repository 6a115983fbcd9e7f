"""Which matches a tournament plays (its schedule): a round robin, every pair of distinct players, or a
gauntlet, one player against each of the others.

Every pair meets in ``2 N`` games:

* two players of the two-player arena play two matches of ``N`` games, one with each on the right
  (green) paddle, so that any advantage of a side cancels out;
* a pair with ``cpu`` (the Atari's own opponent, which only ever plays the left paddle) plays one
  match of ``2 N`` games in the single-player env, the other player on the right.

A match is the unit that is played, stored and resumed. Its seed is
``derive_seed(tournament_seed, right_spec, left_spec)`` and game ``i`` of it is seeded with
``derive_seed(match_seed, i)`` (:func:`tournaments.play.match.play_match`), so every match has the same
result whatever the order, the number of workers or the backend that plays it.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path

from agents.entrants import is_cpu, resolve
from arena.core.errors import UserError
from arena.core.seeds import derive_seed
from tournaments.play.match import play_match
from tournaments.play.players import DEFAULT_ACT_TIMEOUT_S
from tournaments.play.rules import GameRules
from tournaments.results.configs import TournamentConfig
from tournaments.results.records import MatchRecord


class PlayerListError(UserError, ValueError):
    """A player list that cannot make a tournament: too short, duplicated or unknown players."""


def canonical_players(specs: list[str]) -> tuple[str, ...]:
    """The players as canonical spec strings (:func:`agents.registry.canonical`), in the order given, so
    that two spellings of one player (``tracker(deadzone=2)``, ``tracker( deadzone=2.0 )``) are refused as
    one player given twice; every one is resolved (:func:`~agents.entrants.resolve`) so that an unknown name, a
    bad parameter or a missing checkpoint is refused before anything is played."""
    players = tuple(resolve(spec).spec for spec in specs)
    if len(players) < 2:
        raise PlayerListError(f"a tournament needs at least two players, got {len(players)}")
    duplicated = sorted({player for player in players if players.count(player) > 1})
    if duplicated:
        spellings = ", ".join(spec for spec, player in zip(specs, players, strict=True) if player in duplicated)
        raise PlayerListError(f"player {', '.join(duplicated)} given more than once (as {spellings})")
    return players


@dataclass(frozen=True)
class MatchTask:
    """One scheduled match: everything :func:`tournaments.play.match.play_match` needs, and picklable; a
    job of the executors (:class:`tournaments.competitions.executors.Job`) whose result is its record."""

    right: str
    left: str
    games: int
    seed: int
    rules: GameRules
    learn: bool
    opening_seed: int | None = None  # shared by both sides of a pairing: its game pairs
    act_timeout: float | None = DEFAULT_ACT_TIMEOUT_S  # seconds per call of act(); None: no limit
    match_timeout: float | None = None  # seconds for the whole match; None: no limit
    folder: Path = Path()  # what the players' checkpoint paths are relative to: the results file's folder

    @property
    def key(self) -> tuple[str, str]:
        """What identifies the match within its tournament (the store keeps it unique)."""
        return self.right, self.left

    @property
    def name(self) -> str:
        return f"match {self.right} vs {self.left}"

    @property
    def limit_s(self) -> float | None:
        return self.match_timeout

    def run(self) -> MatchRecord:
        """Play the match, its players built afresh from their specs."""
        started = time.perf_counter()
        match = play_match(
            resolve(self.right, folder=self.folder),
            resolve(self.left, folder=self.folder),
            self.games,
            self.seed,
            rules=self.rules,
            learn=self.learn,
            opening_seed=self.opening_seed,
            act_timeout=self.act_timeout,
            match_timeout=self.match_timeout,
        )
        return MatchRecord(self.right, self.left, self.seed, match.games, time.perf_counter() - started)

    def failed(self, error: str, wall_s: float, infrastructure: bool = False) -> MatchRecord:
        """The record of a match that did not finish: no games, the traceback (or its worker's end) as its error."""
        return MatchRecord(self.right, self.left, self.seed, [], wall_s, error, infrastructure)


def opening_seed(config: TournamentConfig, right: str, left: str) -> int:
    """The seed of a pairing's openings, the same for both of its matches: opening ``i`` is a game pair."""
    return derive_seed(config.seed, "openings", *sorted((right, left)))


def pairs(config: TournamentConfig) -> list[tuple[str, str]]:
    """Who meets whom: every pair of players in a round robin, the gauntlet player and each other player
    in a gauntlet (fastchess's two competitions over the same matches)."""
    if config.gauntlet is None:
        return list(combinations(config.players, 2))
    return [(config.gauntlet, player) for player in config.players if player != config.gauntlet]


def schedule(config: TournamentConfig) -> list[MatchTask]:
    """The tournament's matches, pair by pair in the order the players were given."""

    def task(right: str, left: str, games: int) -> MatchTask:
        seed = derive_seed(config.seed, right, left)
        return MatchTask(right, left, games, seed, config.rules, config.learn, opening_seed(config, right, left))

    tasks: list[MatchTask] = []
    for first, second in pairs(config):
        if is_cpu(first) or is_cpu(second):
            player, cpu = (second, first) if is_cpu(first) else (first, second)
            tasks.append(task(player, cpu, 2 * config.games))
        else:
            tasks += [task(first, second, config.games), task(second, first, config.games)]
    return tasks
