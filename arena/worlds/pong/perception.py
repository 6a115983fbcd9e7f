"""The paper's Pong perception: ball and paddles from pixels, ball velocity from three frames.

Implements "The environment and data gathering" and the velocity estimate of "Implementing MPC"
(eqs. 4-5 of Rathi, Ferraro & Russo):

* crop the score and the walls (rows 35-195 of the 210x160 frame) and downsample by 2 to 80x80;
* the ball is the pixels of value 236, the right (green) paddle 92, the left (orange) paddle 213,
  all read in the red channel;
* the whole frame is scanned until the ball is found, then only an 80x12 window around its last column;
* velocity = mean of the last two position differences plus zero-mean noise whose variance is the
  variance of those two differences, or the latest difference alone after an impact (the two
  differences have opposite signs).

Egocentric frame (the paper's): coordinates in 80x80 grid units, origin at the bottom-right corner
*as the player sees it*, x growing towards the opponent and y growing upwards. A negative x-velocity
therefore always means the ball is coming at you, and both sides get the same geometry: the own
paddle line sits at x ~ 8.5 and the opponent's at x ~ 70.5. Detection runs once per frame; the two
players' features are two views of that one detection.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arena.core.sides import Side, other_side

CROP_TOP, CROP_BOTTOM = 35, 195  # rows kept: below the score and top wall, above the bottom wall
GRID = 80  # the cropped 160x160 court downsampled by 2
BALL_VALUE = 236
PADDLE_VALUE: dict[Side, int] = {"right": 92, "left": 213}
WINDOW_COLUMNS = 12  # the paper's 80x12 search window around the ball's last position
OWN_PADDLE_X = GRID - 1 - 70.5  # right paddle columns 140-143 -> grid columns 70-71, mirrored
# Paddles only move vertically: the right one always covers grid column 70, the left one column 8.
PADDLE_COLUMN: dict[Side, int] = {"right": 70, "left": 8}

FEATURE_NAMES = ("ball_x", "ball_y", "ball_vx", "ball_vy", "ball_visible", "paddle_y", "opponent_y")
MAX_SPEED = float(GRID)  # no real ball moves a whole court per step; bounds the observation space
FEATURES_LOW = np.array([0, 0, -MAX_SPEED, -MAX_SPEED, 0, 0, 0], dtype=np.float32)
FEATURES_HIGH = np.array([GRID - 1, GRID - 1, MAX_SPEED, MAX_SPEED, 1, GRID - 1, GRID - 1], dtype=np.float32)


@dataclass(frozen=True, slots=True)
class PongFeatures:
    """What one player perceives, in its egocentric frame (see the module docstring)."""

    ball_x: float
    ball_y: float
    ball_vx: float
    ball_vy: float
    ball_visible: bool
    paddle_y: float
    opponent_y: float

    @classmethod
    def from_array(cls, vector: np.ndarray) -> PongFeatures:
        """The features of an observation's ``"features"`` vector (:meth:`PongPerception.features_array`)."""
        bx, by, vx, vy, visible, paddle, opponent = vector.tolist()
        return cls(bx, by, vx, vy, visible >= 0.5, paddle, opponent)


def court(frame: np.ndarray) -> np.ndarray:
    """The 80x80 red-channel court of a 210x160x3 frame (a strided view, no copy)."""
    return frame[CROP_TOP:CROP_BOTTOM:2, ::2, 0]


def estimate_velocity(history: list[tuple[float, float]], rng: np.random.Generator) -> tuple[float, float]:
    """Eq. (5): ball velocity from the current and two previous positions, per axis.

    With three positions: the mean of the two differences plus N(0, var(differences)) noise, or
    the latest difference alone when the differences have opposite signs (an impact). With two
    positions the latest difference; with fewer, zero. (Plain floats: this runs every step.)
    """
    if len(history) < 2:
        return 0.0, 0.0
    (x0, y0), (x1, y1) = history[-2], history[-1]
    if len(history) < 3:
        return x1 - x0, y1 - y0
    xp, yp = history[-3]
    noise_x, noise_y = rng.standard_normal(2)
    return _axis_velocity(x1 - x0, x0 - xp, noise_x), _axis_velocity(y1 - y0, y0 - yp, noise_y)


def _axis_velocity(latest: float, previous: float, noise: float) -> float:
    if latest * previous < 0:  # an impact between the two differences
        return latest
    return 0.5 * (latest + previous) + noise * 0.5 * abs(latest - previous)  # std of [v1, v2] is |v1 - v2| / 2


class PongPerception:
    """Stateful detector: one :meth:`update` per env step, then :meth:`features` for either side."""

    def __init__(self, seed: int | None = None) -> None:
        self.reset(seed)

    def reset(self, seed: int | None = None) -> None:
        """Forget the ball; reseed the velocity noise."""
        self._rng = np.random.default_rng(seed)
        self._history: list[tuple[float, float]] = []  # ball (column, row) in grid units, oldest first
        self._last_column: float | None = None
        self._paddle_row: dict[Side, float] = {"right": GRID / 2, "left": GRID / 2}
        self._velocity = (0.0, 0.0)
        self.full_scans = 0

    def update(self, frame: np.ndarray) -> None:
        """Detect ball and paddles in one 210x160x3 frame (blank frames and a missing ball are normal)."""
        red = court(frame)
        ball = self._find_ball(red)
        if ball is None:
            self._history.clear()
            self._velocity = (0.0, 0.0)
        else:
            self._history = [*self._history[-2:], ball]
            self._last_column = ball[0]
            self._velocity = estimate_velocity(self._history, self._rng)
        for side, value in PADDLE_VALUE.items():
            rows = np.flatnonzero(red[:, PADDLE_COLUMN[side]] == value)
            if rows.size:  # a paddle hidden off the court keeps its last known position
                self._paddle_row[side] = (rows[0] + rows[-1]) / 2  # a paddle is one vertical run

    def _find_ball(self, red: np.ndarray) -> tuple[float, float] | None:
        if self._last_column is not None:
            left = max(0, int(self._last_column) - WINDOW_COLUMNS // 2)
            rows, cols = np.nonzero(red[:, left : left + WINDOW_COLUMNS] == BALL_VALUE)
            if rows.size:
                return cols.sum() / cols.size + left, rows.sum() / rows.size
        self.full_scans += 1
        rows, cols = np.nonzero(red == BALL_VALUE)
        if not rows.size:
            self._last_column = None
            return None
        return cols.sum() / cols.size, rows.sum() / rows.size

    @property
    def ball_visible(self) -> bool:
        """Whether the latest frame shows the ball (a ball is in play)."""
        return bool(self._history)

    def features(self, side: Side) -> PongFeatures:
        """The latest detection in ``side``'s egocentric frame."""
        return PongFeatures.from_array(self.features_array(side))

    def features_array(self, side: Side) -> np.ndarray:
        """:meth:`features` as the observation's float32 vector (built directly: it runs every step)."""
        visible = bool(self._history)
        column, row = self._history[-1] if visible else (GRID / 2, GRID / 2)
        d_column, d_row = self._velocity
        opponent = other_side(side)
        return np.array(
            [
                GRID - 1 - column if side == "right" else column,
                GRID - 1 - row,
                _clamp_speed(-d_column if side == "right" else d_column),
                _clamp_speed(-d_row),
                visible,
                GRID - 1 - self._paddle_row[side],
                GRID - 1 - self._paddle_row[opponent],
            ],
            dtype=np.float32,
        )


def _clamp_speed(speed: float) -> float:
    """Velocities within the observation space (positions are on the grid by construction)."""
    return max(-MAX_SPEED, min(MAX_SPEED, speed))
