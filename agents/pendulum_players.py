"""The paper's players on the inverted pendulum: Q-L alone, MPRL with a safety controller, and MPC alone.

Q-L's state (:class:`PendulumTask`) is three ints:

* the angle bin of θ with edges 135, 150, 160, 170, 175, 178, 180, 182, 185, 190, 200, 210, 225° (14 bins;
  everything below 135° is bin 0, everything above 225° bin 13), finest around upright;
* the bin of θ̇ with edges −200, −100, −50, −20, −5, 0, 5, 20, 50, 100, 200 °/s (12 bins);
* the env speed level nearest to the cart's speed ẋ (the servo tracks the last command within a few steps).

Every step is rewarded (±1), so Q-L learns on every step; a fall's reset is not an episode end (the env's
episodes have a fixed length), so the update of the falling step bootstraps from the reset state.

MPRL (:class:`PendulumMPRL`) is Algorithm 1 over :class:`SafetyTask`: the model is "available" when θ is
outside the safe region, i.e. θ ≤ 135° or θ ≥ 225°, and then the controller acts: by default the paper's
rule (``controller="rule"``: cart full speed left at ≤ 135°, full speed right at ≥ 225°), or with
``controller="mpc"`` the linear MPC of :mod:`agents.pendulum_mpc`. Inside the region Q-L acts.

``lookahead`` (seconds, default 0 = the paper's rule) moves the handover earlier, as Pong's handover
uses the ball model's prediction: the controller takes over when the constant-rate prediction
θ + θ̇·lookahead is outside the safe region, i.e. when the pole is about to leave it. Here the paper's
handover acts too late for a speed-commanded cart to recover (benchmarks/pendulum_league.py):
``mprl(controller=mpc,lookahead=0.7)`` is the configuration that keeps the pole in the band.
"""

from __future__ import annotations

import bisect
from typing import Any, ClassVar

import numpy as np

from agents.base import Agent
from agents.mprl import MPRLAgent
from agents.pendulum_mpc import PendulumMPC
from agents.qlearning import QLearningAgent
from agents.qtable import State
from arena.core.errors import UserError
from arena.worlds.pendulum.env import CartPendulum
from arena.worlds.pendulum.physics import SAFE_BAND

ANGLE_EDGES = (135.0, 150.0, 160.0, 170.0, 175.0, 178.0, 180.0, 182.0, 185.0, 190.0, 200.0, 210.0, 225.0)
RATE_EDGES = (-200.0, -100.0, -50.0, -20.0, -5.0, 0.0, 5.0, 20.0, 50.0, 100.0, 200.0)
CONTROLLERS = ("rule", "mpc")


class PlayerParameterError(UserError, ValueError):
    """A pendulum player's parameter out of range (α, γ, ε outside [0, 1], an unknown controller...)."""


def _checked(alpha: float, gamma: float, epsilon: float) -> None:
    for name, value in (("alpha", alpha), ("gamma", gamma), ("epsilon", epsilon)):
        if not 0 <= value <= 1:
            raise PlayerParameterError(f"{name} must be in [0, 1], got {value}")


class PendulumTask:
    """Q-L's view of the pendulum with the env's default speed levels (see the module docstring)."""

    state_dim = 3

    def __init__(self, env: CartPendulum | None = None) -> None:
        self.env = env if env is not None else CartPendulum()
        self.speeds = np.array(self.env.speeds)
        self.n_actions = len(self.speeds)

    def state(self, observation: np.ndarray) -> State:
        theta, rate, _, speed = (float(value) for value in observation)
        level = int(np.abs(self.speeds - speed).argmin())
        return (bisect.bisect(ANGLE_EDGES, theta), bisect.bisect(RATE_EDGES, rate), level)


class SafetyTask(PendulumTask):
    """:class:`PendulumTask` plus the safety controller that takes over outside [135°, 225°]."""

    def __init__(self, controller: str = "rule", lookahead: float = 0.0, env: CartPendulum | None = None) -> None:
        super().__init__(env)
        if controller not in CONTROLLERS:
            raise PlayerParameterError(f"unknown controller {controller!r}; known: {', '.join(CONTROLLERS)}")
        if lookahead < 0:
            raise PlayerParameterError(f"lookahead must be ≥ 0 seconds, got {lookahead}")
        self.mpc = PendulumMPC(self.env) if controller == "mpc" else None
        self.lookahead = lookahead

    def model_action(self, observation: np.ndarray) -> int | None:
        theta = float(observation[0])
        predicted = theta + self.lookahead * float(observation[1])  # θ̇ in °/s
        if SAFE_BAND[0] < theta < SAFE_BAND[1] and SAFE_BAND[0] < predicted < SAFE_BAND[1]:
            return None
        if self.mpc is not None:
            return self.mpc.action(observation)
        outside = theta if not SAFE_BAND[0] < theta < SAFE_BAND[1] else predicted  # where the pole is leaving
        return 0 if outside <= SAFE_BAND[0] else self.n_actions - 1  # the paper: left at ≤ 135°, right at ≥ 225°


class PendulumQL(QLearningAgent):
    """Q-learning alone (eq. 2) on the discretised pendulum; learns from every step's ±1 reward."""

    name: ClassVar[str] = "ql"
    envs: ClassVar[tuple[str, ...]] = ("pendulum",)

    def __init__(self, alpha: float = 0.7, gamma: float = 0.7, epsilon: float = 0.0) -> None:
        _checked(alpha, gamma, epsilon)
        super().__init__(PendulumTask(), alpha, gamma, epsilon)


class PendulumMPRL(MPRLAgent):
    """MPRL (Algorithm 1): a safety controller outside [135°, 225°] shaping Q-L (r̄/r̲), Q-L inside."""

    name: ClassVar[str] = "mprl"
    envs: ClassVar[tuple[str, ...]] = ("pendulum",)

    def __init__(
        self,
        r_agree: float = 0.1,
        r_disagree: float = 0.0,
        alpha: float = 0.7,
        gamma: float = 0.7,
        epsilon: float = 0.0,
        controller: str = "rule",
        lookahead: float = 0.0,
    ) -> None:
        _checked(alpha, gamma, epsilon)
        super().__init__(SafetyTask(controller, lookahead), r_agree, r_disagree, alpha, gamma, epsilon)


class PendulumMPCPlayer(Agent):
    """Linear MPC alone (OSQP) on the cart-pole linearised about upright, with the safety band as a constraint."""

    name: ClassVar[str] = "mpc"
    envs: ClassVar[tuple[str, ...]] = ("pendulum",)

    def __init__(self, horizon: int = 20, speed_weight: float = 0.1, angle_margin: float = 5.0) -> None:
        super().__init__()
        if horizon < 1 or speed_weight <= 0 or not 0 <= angle_margin < SAFE_BAND[1] - 180.0:
            raise PlayerParameterError("mpc needs horizon ≥ 1, speed_weight > 0 and angle_margin in [0, 45)")
        self.mpc = PendulumMPC(CartPendulum(), horizon, speed_weight=speed_weight, angle_margin=angle_margin)

    def reset(self, seed: int | None = None) -> None:
        self.mpc.solves = self.mpc.fallbacks = 0

    def act(self, observation: Any) -> int:
        return self.mpc.action(observation)

    def stats(self) -> dict[str, float]:
        return {"qp_solves": float(self.mpc.solves), "qp_fallbacks": float(self.mpc.fallbacks)}
