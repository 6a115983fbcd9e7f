"""The uniformly random player: a baseline and a smoke test for every env."""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from agents.base import Agent


class RandomAgent(Agent):
    """Uniformly random actions (stay/up/down), seeded per game."""

    name: ClassVar[str] = "random"
    envs: ClassVar[tuple[str, ...]] = ("pong",)

    def __init__(self, actions: int = 3) -> None:
        super().__init__()
        self.actions = actions
        self._rng = np.random.default_rng()

    def reset(self, seed: int | None = None) -> None:
        self._rng = np.random.default_rng(seed)

    def act(self, observation: Any) -> int:
        return int(self._rng.integers(self.actions))
