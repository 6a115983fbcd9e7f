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

from dataclasses import astuple, dataclass
from typing import Literal

import numpy as np

Side = Literal["right", "left"]
SIDES: tuple[Side, Side] = ("right", "left")

CROP_TOP, CROP_BOTTOM = 35, 195  # rows kept: below the score and top wall, above the bottom wall
GRID = 80  # the cropped 160x160 court downsampled by 2
BALL_VALUE = 236
PADDLE_VALUE: dict[Side, int] = {"right": 92, "left": 213}
WINDOW_COLUMNS = 12  # the paper's 80x12 search window around the ball's last position
OWN_PADDLE_X = GRID - 1 - 70.5  # right paddle columns 140-143 -> grid columns 70-71, mirrored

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

    def as_array(self) -> np.ndarray:
        """The features as the float32 vector of the observation's ``"features"`` entry."""
        return np.clip(np.array(astuple(self), dtype=np.float32), FEATURES_LOW, FEATURES_HIGH)

    @classmethod
    def from_array(cls, vector: np.ndarray) -> PongFeatures:
        """Inverse of :meth:`as_array`."""
        bx, by, vx, vy, visible, paddle, opponent = (float(v) for v in vector)
        return cls(bx, by, vx, vy, visible >= 0.5, paddle, opponent)


def court(frame: np.ndarray) -> np.ndarray:
    """The 80x80 red-channel court of a 210x160x3 frame (a strided view, no copy)."""
    return frame[CROP_TOP:CROP_BOTTOM:2, ::2, 0]


def estimate_velocity(history: list[tuple[float, float]], rng: np.random.Generator) -> tuple[float, float]:
    """Eq. (5): ball velocity from the current and two previous positions, per axis.

    With three positions: the mean of the two differences plus N(0, var(differences)) noise, or
    the latest difference alone when the differences have opposite signs (an impact). With two
    positions the latest difference; with fewer, zero.
    """
    if len(history) < 2:
        return 0.0, 0.0
    latest = np.subtract(history[-1], history[-2])
    if len(history) < 3:
        return float(latest[0]), float(latest[1])
    previous = np.subtract(history[-2], history[-3])
    mean = 0.5 * (latest + previous)
    std = 0.5 * np.abs(latest - previous)  # sqrt(var([v1, v2])) for two samples
    noisy = mean + rng.normal(0.0, 1.0, size=2) * std
    velocity = np.where(latest * previous < 0, latest, noisy)
    return float(velocity[0]), float(velocity[1])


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
            rows = np.nonzero((red == value).any(axis=1))[0]
            if rows.size:  # a paddle hidden off the court keeps its last known position
                self._paddle_row[side] = float(rows.mean())

    def _find_ball(self, red: np.ndarray) -> tuple[float, float] | None:
        if self._last_column is not None:
            left = max(0, int(self._last_column) - WINDOW_COLUMNS // 2)
            rows, cols = np.nonzero(red[:, left : left + WINDOW_COLUMNS] == BALL_VALUE)
            if rows.size:
                return float(cols.mean()) + left, float(rows.mean())
        self.full_scans += 1
        rows, cols = np.nonzero(red == BALL_VALUE)
        if not rows.size:
            self._last_column = None
            return None
        return float(cols.mean()), float(rows.mean())

    def features(self, side: Side) -> PongFeatures:
        """The latest detection in ``side``'s egocentric frame."""
        visible = bool(self._history)
        column, row = self._history[-1] if visible else (GRID / 2, GRID / 2)
        d_column, d_row = self._velocity
        ball_x = GRID - 1 - column if side == "right" else column
        ball_vx = -d_column if side == "right" else d_column
        opponent: Side = "left" if side == "right" else "right"
        return PongFeatures(
            ball_x=ball_x,
            ball_y=GRID - 1 - row,
            ball_vx=ball_vx,
            ball_vy=-d_row,
            ball_visible=visible,
            paddle_y=GRID - 1 - self._paddle_row[side],
            opponent_y=GRID - 1 - self._paddle_row[opponent],
        )
