"""The paper's paddle model, eq. (6): y(t+1) = y(t) + k·u(t), u ∈ {−1, 0, +1} (down, stay, up).

The paper writes k = 1 in its own units; here k is **identified from the real emulator** in the 80×80
egocentric grid by :func:`identify_gain` (least squares of Δy on u over random held actions, samples
near the court limits left out)::

    PYTHONPATH=$PWD python benchmarks/identify_paddle.py --steps 20000 --seed 0

whose fit is :data:`PADDLE_GAIN`, in grid units per step of 4 frames (docs/results.md, "Models", has
the fit with its R², and :func:`identify_gain`'s inertial fit Δy(t+1) = a·Δy(t) + b·u(t)). The Atari
paddle has inertia: held, it speeds up over its first steps, and it coasts after release, so the linear
model is off by more than the paddle's half-height on the steps where the action changes. MPC keeps the
paper's first-order model and copes with the inertia by re-planning every step, a dead-zone on its first
control (:mod:`agents.mpc`) and a coasted initial height (:class:`CoastingPaddle`).

Court limits: the perceived paddle centre (mean of the visible paddle rows) ranges over
[PADDLE_Y_MIN, PADDLE_Y_MAX] = [0.5, 78.0] because the paddle slides partly under the walls.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from arena.worlds.pong.actions import DOWN, STAY, UP
from arena.worlds.pong.perception import PongFeatures
from arena.worlds.pong.vs_cpu import PongVsCPU

PADDLE_GAIN = 9.87  # k, grid units per step (identified, see the module docstring)
PADDLE_Y_MIN, PADDLE_Y_MAX = 0.5, 78.0
CONTROL: dict[int, int] = {STAY: 0, UP: 1, DOWN: -1}  # discrete action -> u
FREE_MARGIN = 6.0  # samples whose paddle is this close to a limit are not free motion


@dataclass(frozen=True)
class PaddleFit:
    """Least-squares fits of the paddle's motion."""

    k: float  # Δy = k·u
    r2: float
    rms_residual: float
    inertia_a: float  # Δy(t+1) = a·Δy(t) + b·u(t)
    inertia_b: float
    inertia_r2: float
    samples: int


def record_paddle(steps: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Drive the real emulator (vs the CPU) with random actions held 1-10 steps; return the perceived
    paddle heights y_0..y_steps and the controls u_0..u_{steps−1}."""
    rng = np.random.default_rng(seed)
    env = PongVsCPU(obs_type="features")
    observation, _ = env.reset(seed=seed)
    heights = [PongFeatures.from_array(observation).paddle_y]
    controls: list[int] = []
    action, hold = STAY, 0
    while len(controls) < steps:
        if hold == 0:
            action, hold = int(rng.choice([STAY, UP, DOWN])), int(rng.integers(1, 11))
        observation, _, terminated, truncated, _ = env.step(action)
        hold -= 1
        controls.append(CONTROL[action])
        heights.append(PongFeatures.from_array(observation).paddle_y)
        if terminated or truncated:
            observation, _ = env.reset(seed=seed + len(controls))
            heights[-1] = np.nan  # the reset breaks the trajectory
            heights.append(PongFeatures.from_array(observation).paddle_y)
            controls.append(0)
    env.close()
    return np.array(heights[: steps + 1]), np.array(controls[:steps], dtype=float)


def _r2(target: np.ndarray, residual: np.ndarray) -> float:
    return 1.0 - float(residual @ residual) / float(((target - target.mean()) ** 2).sum())


def identify_gain(heights: np.ndarray, controls: np.ndarray) -> PaddleFit:
    """Fit k of Δy = k·u by least squares on free motion (away from the limits), and the inertial
    model Δy(t+1) = a·Δy(t) + b·u(t) for comparison."""
    delta = np.diff(heights)
    free = (
        np.isfinite(delta)
        & (np.minimum(heights[:-1], heights[1:]) > PADDLE_Y_MIN + FREE_MARGIN)
        & (np.maximum(heights[:-1], heights[1:]) < PADDLE_Y_MAX - FREE_MARGIN)
    )
    u, dy = controls[free], delta[free]
    k = float(u @ dy / (u @ u))
    residual = dy - k * u
    both = free[1:] & free[:-1]
    features = np.column_stack([delta[:-1][both], controls[1:][both]])
    target = delta[1:][both]
    (a, b), *_ = np.linalg.lstsq(features, target, rcond=None)
    return PaddleFit(
        k=k,
        r2=_r2(dy, residual),
        rms_residual=float(np.sqrt(np.mean(residual**2))),
        inertia_a=float(a),
        inertia_b=float(b),
        inertia_r2=_r2(target, target - features @ np.array([a, b])),
        samples=int(free.sum()),
    )


PADDLE_COAST = 0.5  # a of the inertial fit: the share of the last step's motion the paddle keeps


class CoastingPaddle:
    """Where the paddle will be once its inertia is spent: y + a·(y − y_previous), a = PADDLE_COAST.

    The first-order model of eq. (6) ignores the paddle's momentum, so MPC fed the raw height chatters
    around its target (it stops pushing, the paddle coasts past, it pushes back). Feeding MPC this
    coasted height instead is the one place the identified inertia is used. Call :meth:`update` once per
    step, with every observation, and :meth:`reset` at each game start.
    """

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._previous: float | None = None

    def update(self, paddle_y: float) -> float:
        velocity = 0.0 if self._previous is None else paddle_y - self._previous
        self._previous = paddle_y
        return paddle_y + PADDLE_COAST * velocity
