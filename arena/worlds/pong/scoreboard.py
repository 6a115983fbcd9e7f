"""Points, the points-to-win rule and the step cap of a Pong game, shared by both Pong envs.

Each action is repeated for ``frame_skip`` frames (4, as PongDeterministic-v4) and the rewards summed: +1
when the opponent misses, -1 when you miss (one point per step at most: see :meth:`Scoreboard.record`). A
game ends when a player reaches ``points_to_win`` (21) and is truncated after ``max_steps`` agent steps so
endless rallies end; ``info["truncated_by_step_cap"]`` says which happened. The default cap,
:data:`DEFAULT_MAX_STEPS`, ends a game before its step 16 303: a rally still going there ends with the ball
gone from the screen and every later point scored by the left player, whoever plays it (docs/seats.md,
"Long games"), so a longer game is decided by the seat.

A step's info holds numbers only, as numpy scalars, under the same keys every step: clients make a tensor of
every value (TorchRL's PettingZoo wrapper of each key it saw at reset; its ``default_info_dict_reader`` reads
each value's ``dtype``, which Python's numbers lack). The game's fingerprint, a hex digest, is read from the
env instead (``env.fingerprint``).

The fingerprint says which game was played: it digests the emulator's RAM where the game started (after its
opening), and the step, the scorer and the RAM of every point and of the step cap's step. Two games share it
only if they start from the same position and every point and their end fall at the same steps in the same
emulator states; two games without a point (0-0 at the step cap) from different openings differ.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable

import numpy as np

from arena.core.sides import Side, other_side

DEFAULT_MAX_STEPS = 16_000  # below step 16 303 (the module docstring)


class Scoreboard:
    """Points, the points-to-win rule and the step cap, shared by both envs."""

    def __init__(self, points_to_win: int, max_steps: int) -> None:
        if points_to_win < 1 or max_steps < 1:
            raise ValueError("points_to_win and max_steps must be positive")
        self.points_to_win, self.max_steps = points_to_win, max_steps
        self.reset()

    def reset(self, start_ram: np.ndarray | None = None) -> None:
        """A new game, started at the emulator's ``start_ram`` (the RAM after the opening)."""
        self.points: dict[Side, int] = {"right": 0, "left": 0}
        self.steps = 0
        # What the fingerprint digests, kept as bytes rather than as a running hash object so that a
        # scoreboard can be copied and pickled with its env (some 140 bytes a point).
        self._timeline = bytearray(b"" if start_ram is None else start_ram.tobytes())
        self.fingerprint = hashlib.sha256(self._timeline).hexdigest()[:16]

    def saved(self) -> tuple[dict[Side, int], int, bytes]:
        """The game's score so far, for :meth:`restore`."""
        return dict(self.points), self.steps, bytes(self._timeline)

    def restore(self, saved: tuple[dict[Side, int], int, bytes]) -> None:
        points, self.steps, timeline = saved
        self.points, self._timeline = dict(points), bytearray(timeline)
        self.fingerprint = hashlib.sha256(self._timeline).hexdigest()[:16]

    def record(self, emulator_reward: float, ram: Callable[[], np.ndarray] | None = None) -> float:
        """Count one step; returns the right player's reward: +1, −1 or 0. ``ram`` reads the emulator's RAM,
        which the game's fingerprint takes in at every point (with the step and who scored) and at the step
        cap's step, so that two games share a fingerprint only if they are the same game.

        A step of 4 frames holds at most one point, so only the sign of the emulator's reward counts. The
        emulator's own reward is the change of the score difference, and after very long rallies the ROM
        has been seen to reset the CPU's score (a +9 "reward" at step 16 303 of a game vs the CPU,
        tests/test_pong.py), which would otherwise count as nine points."""
        self.steps += 1
        reward = float((emulator_reward > 0) - (emulator_reward < 0))  # its sign, without a numpy call every step
        if reward > 0:
            self.points["right"] += 1
        elif reward < 0:
            self.points["left"] += 1
        if reward or self.steps >= self.max_steps:  # the fingerprint: who scored at which step, in which state
            self._timeline += f"{self.steps}{'+' if reward > 0 else '-' if reward else '|'}".encode()
            if ram is not None:
                self._timeline += ram().tobytes()
            self.fingerprint = hashlib.sha256(self._timeline).hexdigest()[:16]
        return reward

    @property
    def decided(self) -> bool:
        return max(self.points.values()) >= self.points_to_win

    @property
    def capped(self) -> bool:
        return not self.decided and self.steps >= self.max_steps

    def info(self, side: Side) -> dict[str, np.generic]:
        other = other_side(side)
        return {
            "points": np.int64(self.points[side]),
            "opponent_points": np.int64(self.points[other]),
            "steps": np.int64(self.steps),
            "truncated_by_step_cap": np.bool_(self.capped),
        }
