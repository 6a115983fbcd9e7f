"""The paper's ball model, eq. (4): constant velocity between impacts, x(t+1) = x(t) + v_x,
y(t+1) = y(t) + v_y, with v from the perception's three-frame estimate (eq. 5, noise included,
:mod:`arena.worlds.pong.perception`) and specular reflection at the top and bottom walls.

Propagated to the own paddle line x = OWN_PADDLE_X it gives the intercept height y_ball(t+T) and the
horizon T used by MPC and by the handover condition. Reflection is computed in closed form by unfolding
the walls (a triangle wave), so any number of bounces costs the same. Wall limits are the extreme ball
centres seen in the 80×80 grid (0.5 at the bottom, 78.5 at the top).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from arena.worlds.pong.perception import OWN_PADDLE_X

BALL_Y_MIN, BALL_Y_MAX = 0.5, 78.5


@dataclass(frozen=True, slots=True)
class Intercept:
    """Where (``y``) and after how many steps (``steps`` = T, at least 1) the ball reaches the paddle
    line; ``bounces`` counts the wall reflections on the way."""

    y: float
    steps: int
    bounces: int


def reflect(y: float, low: float = BALL_Y_MIN, high: float = BALL_Y_MAX) -> tuple[float, int]:
    """Fold a free-flight height into [low, high] as the walls reflect it; also the number of bounces."""
    span = high - low
    offset = y - low
    bounces = math.floor(offset / span)
    folded = offset - bounces * span
    if bounces % 2:
        folded = span - folded
    return low + folded, abs(bounces)


def predict_intercept(x: float, y: float, vx: float, vy: float, line_x: float = OWN_PADDLE_X) -> Intercept | None:
    """Propagate eq. (4) until the ball reaches ``line_x``; None unless it is coming at you (v_x < 0)."""
    if vx >= 0:
        return None
    time = max(0.0, (x - line_x) / -vx)
    height, bounces = reflect(y + vy * time)
    return Intercept(height, max(1, math.ceil(time)), bounces)
