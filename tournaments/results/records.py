"""The records the store holds, one per unit of work as it finishes: a match of a tournament, an episode
of a league, a point of a learning curve."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from tournaments.play.match import GameResult


@dataclass
class MatchRecord:
    """A finished match as played and as stored: its games, or the error that stopped it. ``infrastructure``:
    the error is not the match's own (its worker died, a node was lost), so a rerun plays it again."""

    right: str
    left: str
    seed: int
    games: list[GameResult]
    wall_s: float
    error: str | None = None
    infrastructure: bool = False

    @property
    def key(self) -> tuple[str, str]:
        return self.right, self.left

    @property
    def cause(self) -> str:
        """Why it failed: the last line of its error (a traceback's exception); empty if it did not fail."""
        lines = (self.error or "").strip().splitlines()
        return lines[-1] if lines else ""


@dataclass(frozen=True)
class Episode:
    """One pendulum episode of one player: its reward, steps in the ±5° band, safety violations and falls."""

    reward: float
    band_steps: int
    steps: int
    violations: int
    falls: int
    stats: dict[str, float] = field(default_factory=dict)
    wall_s: float = field(default=0.0, compare=False)  # how long it took is not what happened


@dataclass(frozen=True)
class CurvePoint:
    """One point of a learning curve: a training game (``kind="train"``, played while learning) or a
    greedy evaluation (``"eval"``: the means over its games, learning off). ``step`` counts the learner's
    env steps so far, ``steps`` the game's own; ``stats`` are the learner's statistics after it;
    ``opponent`` is whom the game or evaluation was against and ``side`` where the learner played
    (``"both"``: an evaluation on both)."""

    kind: str
    episode: int
    step: int
    game_reward: float
    points: float
    opponent_points: float
    steps: int
    truncated: bool
    wall_s: float
    stats: dict[str, Any] = field(default_factory=dict)
    opponent: str = ""
    side: str = "right"
