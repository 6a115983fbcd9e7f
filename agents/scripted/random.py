"""The uniformly random player: a baseline and a smoke test."""

from __future__ import annotations

from typing import Annotated, Any, ClassVar

import numpy as np

from agents.base import Agent
from agents.parameters import Range


class RandomPlayer(Agent):
    """Uniformly random actions (stay/up/down), seeded per game."""

    name: ClassVar[str] = "random"
    worlds: ClassVar[tuple[str, ...]] = ("pong",)
    reads_pixels = False

    def __init__(self, actions: Annotated[int, Range(1, 3)] = 3) -> None:
        """``actions``: draw from the first this many actions (1 stays, 2 stay or go up)."""
        super().__init__()
        self.actions = actions
        self._rng = np.random.default_rng()

    def reset(self, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(seed)

    def act(self, observation: Any) -> int:
        return int(self._rng.integers(self.actions))
