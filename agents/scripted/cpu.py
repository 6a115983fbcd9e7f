"""The Atari's built-in CPU opponent, as a player name."""

from __future__ import annotations

from typing import Any, ClassVar

from agents.base import Agent


class CPUPlayer(Agent):
    """The Atari's own opponent: always the left (orange) paddle, played by the emulator (PongVsCPU)."""

    name: ClassVar[str] = "cpu"
    worlds: ClassVar[tuple[str, ...]] = ("pong",)
    takes_checkpoint: ClassVar[bool] = False  # the emulator plays it: there is nothing to load
    reads_pixels = False  # nor anything to observe

    def act(self, observation: Any) -> int:
        raise RuntimeError("the Atari CPU is played by the emulator; matches against it use PongVsCPU")
