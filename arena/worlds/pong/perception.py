"""The paper's Pong perception: ball and paddles from pixels, ball velocity from three frames.

Implements "The environment and data gathering" and the velocity estimate of "Implementing MPC"
(eqs. 4-5 of Rathi, Ferraro & Russo):

* crop the score and the walls (rows 35-195 of the 210x160 frame) and downsample by 2 to 80x80;
* the ball is the pixels of value 236, the right (green) paddle 92, the left (orange) paddle 213,
  all read in the red channel (the envs read the same pixels off the emulator's palette-index screen,
  which is cheaper to grab than the RGB frame: :data:`PALETTE_CODES`);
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

from typing import NamedTuple

import numpy as np

from arena.core.sides import Side

CROP_TOP, CROP_BOTTOM = 35, 195  # rows kept: below the score and top wall, above the bottom wall
GRID = 80  # the cropped 160x160 court downsampled by 2
BALL_VALUE = 236
PADDLE_VALUE: dict[Side, int] = {"right": 92, "left": 213}
# The same pixels on the emulator's own screen, whose bytes are indices into the ALE's NTSC palette (RGB is
# the palette applied to them, ``getScreenRGB``): every palette entry whose red channel is the paper's value.
# Pong draws the ball 14 (0xececec) and the paddles 200 (0x5cba5c) and 56 (0xd5824a); 46 (0xecc860) and
# 94 (0xec8ce0) share the ball's red, and 15 is the grey twin of 14 that the ALE keeps in the odd entries
# (the console never draws an odd index), so a court of indices marks exactly the pixels the red channel
# marks (tests/test_observation_equivalence.py checks it pixel by pixel on replayed games).
BALL_INDICES = (14, 15, 46, 94)
PADDLE_INDICES: dict[Side, tuple[int, ...]] = {"right": (200,), "left": (56,)}
WINDOW_COLUMNS = 12  # the paper's 80x12 search window around the ball's last position
OWN_PADDLE_X = GRID - 1 - 70.5  # right paddle columns 140-143 -> grid columns 70-71, mirrored
# Paddles only move vertically: the right one always covers grid column 70, the left one column 8.
PADDLE_COLUMN: dict[Side, int] = {"right": 70, "left": 8}

FEATURE_NAMES = ("ball_x", "ball_y", "ball_vx", "ball_vy", "ball_visible", "paddle_y", "opponent_y")
MAX_SPEED = float(GRID)  # no real ball moves a whole court per step; bounds the observation space
FEATURES_LOW = np.array([0, 0, -MAX_SPEED, -MAX_SPEED, 0, 0, 0], dtype=np.float32)
FEATURES_HIGH = np.array([GRID - 1, GRID - 1, MAX_SPEED, MAX_SPEED, 1, GRID - 1, GRID - 1], dtype=np.float32)


class CourtCodes(NamedTuple):
    """The byte values that mark the ball and each paddle in a court (:func:`court_bytes`: red values, or
    :func:`screen_court_bytes`: palette indices)."""

    ball: tuple[int, ...]
    paddles: dict[Side, tuple[int, ...]]


RED_CODES = CourtCodes((BALL_VALUE,), {side: (value,) for side, value in PADDLE_VALUE.items()})
PALETTE_CODES = CourtCodes(BALL_INDICES, PADDLE_INDICES)


class PongFeatures(NamedTuple):
    """What one player perceives, in its egocentric frame (see the module docstring).

    A named tuple: immutable, and built in half the time of a frozen dataclass (every Pong player builds
    one from its observation every step)."""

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


def court_bytes(frame: np.ndarray) -> bytes:
    """The 80x80 red-channel court of a 210x160x3 frame, row by row, as bytes: the detection's input.

    Bytes, not an array: ``bytes.find`` finds the few ball pixels and the paddles' first and last rows in
    well under a microsecond each, where numpy's per-call overhead would dominate a pass this small."""
    return frame[CROP_TOP:CROP_BOTTOM:2, ::2, 0].tobytes()


def screen_court_bytes(screen: np.ndarray) -> bytes:
    """The 80x80 court of a 210x160 screen of palette indices (``ale.getScreen``), as :func:`court_bytes`."""
    return screen[CROP_TOP:CROP_BOTTOM:2, ::2].tobytes()


def _offsets(data: bytes, values: tuple[int, ...]) -> list[int]:
    """Every offset of any of ``values`` in ``data`` (a court holds a handful of ball pixels), grouped by
    value: their order does not matter, the centre sums integers."""
    offsets = []
    for value in values:
        at = data.find(value)
        while at >= 0:
            offsets.append(at)
            at = data.find(value, at + 1)
    return offsets


class NormalDraws:
    """A generator's standard normal draws, fetched :attr:`BATCH` at a time.

    The same numbers in the same order as one ``standard_normal`` call per step (numpy fills an array one
    draw after another), as plain floats: a call into numpy's random API costs more than the whole rest of
    the velocity estimate, and the perception needs two draws every step."""

    BATCH = 1024

    def __init__(self, seed: int | None) -> None:
        self._rng = np.random.default_rng(seed)
        self._draws: list[float] = []
        self._next = 0

    def standard_normal(self, size: int) -> list[float]:
        """The next ``size`` draws."""
        if self._next + size > len(self._draws):
            self._draws = self._draws[self._next :] + self._rng.standard_normal(self.BATCH).tolist()
            self._next = 0
        self._next += size
        return self._draws[self._next - size : self._next]


def estimate_velocity(
    history: list[tuple[float, float]], rng: np.random.Generator | NormalDraws
) -> tuple[float, float]:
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
        self._rng = NormalDraws(seed)
        self._history: list[tuple[float, float]] = []  # ball (column, row) in grid units, oldest first
        self._last_column: float | None = None
        self._paddle_row: dict[Side, float] = {"right": GRID / 2, "left": GRID / 2}
        self._velocity = (0.0, 0.0)
        self.full_scans = 0

    def update(self, frame: np.ndarray) -> None:
        """Detect ball and paddles in one 210x160x3 frame (blank frames and a missing ball are normal)."""
        self._detect(court_bytes(frame), RED_CODES)

    def update_screen(self, screen: np.ndarray) -> None:
        """:meth:`update` on the emulator's 210x160 screen of palette indices instead of its RGB frame: the
        same detection, the same features."""
        self._detect(screen_court_bytes(screen), PALETTE_CODES)

    def _detect(self, court: bytes, codes: CourtCodes) -> None:
        ball = self._find_ball(court, codes.ball)
        if ball is None:
            self._history.clear()
            self._velocity = (0.0, 0.0)
        else:
            self._history = [*self._history[-2:], ball]
            self._last_column = ball[0]
            d_column, d_row = estimate_velocity(self._history, self._rng)
            self._velocity = _clamp_speed(d_column), _clamp_speed(d_row)  # within the observation space
        for side, values in codes.paddles.items():
            column = court[PADDLE_COLUMN[side] :: GRID]
            top = bottom = -1
            for value in values:
                at = column.find(value)
                if at >= 0:
                    top = at if top < 0 else min(top, at)
                    bottom = max(bottom, column.rindex(value))
            if top >= 0:  # a paddle hidden off the court keeps its last known position
                self._paddle_row[side] = (top + bottom) / 2  # a paddle is one vertical run

    def _find_ball(self, court: bytes, values: tuple[int, ...]) -> tuple[float, float] | None:
        """The mean (column, row) of the ball pixels in the window around the last column, or, when the
        window holds none, of all ball pixels of the court."""
        pixels = _offsets(court, values)
        if self._last_column is not None:
            left = max(0, int(self._last_column) - WINDOW_COLUMNS // 2)
            window = [offset for offset in pixels if 0 <= offset % GRID - left < WINDOW_COLUMNS]
            if window:
                return _centre(window, left)
        self.full_scans += 1
        if not pixels:
            self._last_column = None
            return None
        return _centre(pixels, 0)

    @property
    def ball_visible(self) -> bool:
        """Whether the latest frame shows the ball (a ball is in play)."""
        return bool(self._history)

    def features(self, side: Side) -> PongFeatures:
        """The latest detection in ``side``'s egocentric frame."""
        return PongFeatures.from_array(self.features_array(side))

    def features_array(self, side: Side) -> np.ndarray:
        """:meth:`features` as the observation's float32 vector (built directly: it runs every step)."""
        history = self._history
        column, row = history[-1] if history else (GRID / 2, GRID / 2)
        d_column, d_row = self._velocity  # clamped, and the bounds are symmetric: negating keeps them
        right, left = GRID - 1 - self._paddle_row["right"], GRID - 1 - self._paddle_row["left"]
        visible = bool(history)
        if side == "right":
            return np.array([GRID - 1 - column, GRID - 1 - row, -d_column, -d_row, visible, right, left], np.float32)
        return np.array([column, GRID - 1 - row, d_column, -d_row, visible, left, right], np.float32)


def _centre(offsets: list[int], left: int) -> tuple[float, float]:
    """The mean (column, row) of pixels at these court offsets, the columns averaged from ``left`` on and
    shifted back (as the paper's window search computes them: the same float to the last bit)."""
    columns = rows = 0
    for offset in offsets:
        row, column = divmod(offset, GRID)
        rows += row
        columns += column - left
    return columns / len(offsets) + left, rows / len(offsets)


def _clamp_speed(speed: float) -> float:
    """Velocities within the observation space (positions are on the grid by construction)."""
    return max(-MAX_SPEED, min(MAX_SPEED, speed))
