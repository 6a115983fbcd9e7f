"""A scripted Pong player that keeps its paddle level with the ball."""

from __future__ import annotations

from typing import Annotated, ClassVar

from agents.base import Agent
from agents.parameters import Range
from arena.worlds.pong.actions import DOWN, STAY, UP
from arena.worlds.pong.perception import GRID, PongFeatures


class TrackerPlayer(Agent):
    """Follows the ball's height (back to mid-court while no ball is in play); a strong scripted baseline."""

    name: ClassVar[str] = "tracker"
    worlds: ClassVar[tuple[str, ...]] = ("pong",)
    reads_pixels = False

    def __init__(self, deadzone: Annotated[float, Range(0, GRID)] = 2.0) -> None:
        """``deadzone``: how far (grid units) the ball may be above or below the paddle before it moves."""
        super().__init__()
        self.deadzone = deadzone

    def act(self, observation: dict) -> int:
        features = PongFeatures.from_array(observation["features"])
        target = features.ball_y if features.ball_visible else GRID / 2
        gap = target - features.paddle_y
        if gap > self.deadzone:
            return UP
        if gap < -self.deadzone:
            return DOWN
        return STAY
