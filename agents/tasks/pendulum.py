"""The inverted pendulum as each algorithm sees it (the paper's "MPRL to control an inverted pendulum");
every task reads the observation ``[θ°, θ̇°/s, x, ẋ]`` of :mod:`arena.worlds.pendulum.env` and answers an
index of the env's ``levels``. Every task takes ``actuator``, the env's (``"speed"``, the default, or
``"authors"``, the authors' bang-bang ±125 N force): it sets the actions (5 speeds, or the 2 forces −125 N
and +125 N, whose indices 0 and 1 are the authors' "left" and "right") and the model the MPC uses. A
league passes its ``--actuator`` to every player (:mod:`tournaments.competitions.league`).

:class:`PendulumState`, Q-L's state, is three ints with the speed servo, two with the force:

* the angle bin of θ with edges 135, 150, 160, 170, 175, 178, 180, 182, 185, 190, 200, 210, 225° (14 bins;
  everything below 135° is bin 0, everything above 225° bin 13), finest around upright;
* the bin of θ̇ with edges −200, −100, −50, −20, −5, 0, 5, 20, 50, 100, 200 °/s (12 bins);
* with the speed servo, the env speed level nearest to the cart's speed ẋ (the servo tracks the last
  command within a few steps). The force actuator has no such level: a force sets the cart's
  acceleration, not its speed, and ẋ enters the pole's motion only through the cart's small friction,
  so Q-L's state is the angle and rate bins alone.

Every step is rewarded (±1), so Q-L learns on every step; a fall's reset is not an episode end (the env's
episodes have a fixed length), so the update of the falling step bootstraps from the reset state. The
"stay" action (``ties="stay"``) is the level nearest to zero: 0 m/s with the speed servo; the force
actuator has no zero, and its "stay" is action 0 (−125 N).

:class:`PendulumControl` is the linear MPC of :mod:`agents.mpc.cartpole_qp` alone, on the actuator's own
model (speed commands, or forces with the force's first value applied as the nearer of ±125 N).

:class:`PendulumHandover`, MPRL's task: the model is "available" when θ is outside the safe region, i.e.
θ ≤ 135° or θ ≥ 225°, and then the controller acts: by default the paper's rule (``controller="rule"``:
cart full speed left at ≤ 135°, full speed right at ≥ 225°; with the force actuator −125 N and +125 N,
as the authors' ``qlearningPendulum.py`` does), or with ``controller="mpc"`` the same MPC as
:class:`PendulumControl`. Inside the region Q-L acts. ``lookahead`` (seconds, default 0 = the paper's
rule) moves the handover earlier, as Pong's handover uses the ball model's prediction: the controller
takes over when the constant-rate prediction θ + θ̇·lookahead is outside the safe region, i.e. when the
pole is about to leave it. Here the paper's handover acts too late for a speed-commanded cart to recover
(benchmarks/pendulum_league.py): ``mprl(controller=mpc,lookahead=0.7)`` is the configuration that keeps
the pole in the band.

:class:`PendulumInput`, what DQN's network sees: the observation scaled to about [-1, 1].
"""

from __future__ import annotations

import bisect
from typing import Annotated, ClassVar

import numpy as np

from agents.base import Task, Transition
from agents.mpc.cartpole_qp import CartPoleQP
from agents.parameters import OneOf, Range
from agents.qlearning.table import State
from arena.worlds.pendulum.env import ACTUATORS, CartPendulum
from arena.worlds.pendulum.physics import SAFE_BAND, UPRIGHT

ANGLE_EDGES = (135.0, 150.0, 160.0, 170.0, 175.0, 178.0, 180.0, 182.0, 185.0, 190.0, 200.0, 210.0, 225.0)
RATE_EDGES = (-200.0, -100.0, -50.0, -20.0, -5.0, 0.0, 5.0, 20.0, 50.0, 100.0, 200.0)
# The observation scaled to about [-1, 1]: θ about upright by the 90° to a fall, θ̇ by a fast swing,
# the cart's position and speed by the top speed (the track is unbounded).
_OBSERVATION_CENTRE = np.array([UPRIGHT, 0.0, 0.0, 0.0], np.float32)
_OBSERVATION_SCALE = np.array([90.0, 200.0, 2.0, 2.0], np.float32)


class PendulumState(Task):
    """Pendulum: binned angle, angular rate and (speed servo) cart speed level, learning from every step's ±1."""

    world: ClassVar[str] = "pendulum"

    def __init__(self, actuator: Annotated[str, OneOf(*ACTUATORS)] = "speed") -> None:
        """``actuator``: the env's, ``speed`` (the speed servo) or ``authors`` (the authors' ±125 N force)."""
        self.actuator = actuator
        self.levels = np.array(CartPendulum(actuator=actuator).levels)
        self.n_actions = len(self.levels)
        self.stay = int(np.abs(self.levels).argmin())  # the level nearest to rest (see the module docstring)
        self.state_dim = 3 if actuator == "speed" else 2

    @property
    def checkpoint_variant(self) -> str:
        """A shipped table fits the speed servo's states only."""
        return "" if self.actuator == "speed" else self.actuator

    def state(self, observation: np.ndarray) -> State:
        theta, rate, _, speed = (float(value) for value in observation)
        bins = (bisect.bisect(ANGLE_EDGES, theta), bisect.bisect(RATE_EDGES, rate))
        if self.actuator != "speed":
            return bins
        return (*bins, int(np.abs(self.levels - speed).argmin()))


class PendulumControl(Task):
    """Pendulum: the cart-pole linearised about upright, the safety band as a soft constraint."""

    world: ClassVar[str] = "pendulum"

    def __init__(
        self,
        horizon: Annotated[int, Range(1, 500)] = 20,
        speed_weight: Annotated[float, Range(1e-6, 1e6)] = 0.1,
        angle_margin: Annotated[float, Range(0, SAFE_BAND[1] - UPRIGHT, open_high=True)] = 5.0,
        actuator: Annotated[str, OneOf(*ACTUATORS)] = "speed",
    ) -> None:
        """``horizon``: the QP's T steps; ``speed_weight``: R, the weight of the command (the speed in
        m/s, or the force as a share of 125 N), in [10⁻⁶, 10⁶], well inside the weights whose Riccati equation (the
        QP's terminal cost) has a finite solution; ``angle_margin``: degrees inside the safety band that the
        constraint keeps free; ``actuator``: the env's, whose model the QP uses."""
        env = CartPendulum(actuator=actuator)
        self.qp = CartPoleQP(env, horizon, speed_weight=speed_weight, angle_margin=angle_margin)

    def reset(self) -> None:
        self.qp.reset_stats()

    def action(self, observation: np.ndarray) -> int:
        return self.qp.action(observation)

    def stats(self) -> dict[str, float]:
        return {"qp_solves": float(self.qp.solves), "qp_fallbacks": float(self.qp.fallbacks)}


class PendulumHandover(PendulumState):
    """Pendulum: a safety controller outside [135°, 225°] (or about to leave it), Q-L inside."""

    def __init__(
        self,
        controller: Annotated[str, OneOf("rule", "mpc")] = "rule",
        lookahead: Annotated[float, Range(0, 10)] = 0.0,
        actuator: Annotated[str, OneOf(*ACTUATORS)] = "speed",
    ) -> None:
        """``controller``: the paper's rule or the MPC; ``lookahead``: seconds of constant-rate prediction
        that move the handover earlier (see the module docstring); ``actuator``: as for Q-L's state."""
        super().__init__(actuator)
        self.control = PendulumControl(actuator=actuator) if controller == "mpc" else None
        self.lookahead = lookahead

    def reset(self) -> None:
        if self.control is not None:
            self.control.reset()

    def model_action(self, observation: np.ndarray) -> int | None:
        theta = float(observation[0])
        predicted = theta + self.lookahead * float(observation[1])  # θ̇ in °/s
        if SAFE_BAND[0] < theta < SAFE_BAND[1] and SAFE_BAND[0] < predicted < SAFE_BAND[1]:
            return None
        if self.control is not None:
            return self.control.action(observation)
        outside = theta if not SAFE_BAND[0] < theta < SAFE_BAND[1] else predicted  # where the pole is leaving
        return 0 if outside <= SAFE_BAND[0] else self.n_actions - 1  # the paper: left at ≤ 135°, right at ≥ 225°

    def stats(self) -> dict[str, float]:
        return {} if self.control is None else self.control.stats()


class PendulumInput(Task):
    """Pendulum: the observation [θ, θ̇, x, ẋ] scaled to about [-1, 1] (an MLP)."""

    world: ClassVar[str] = "pendulum"
    mode = "features"
    shape = (len(_OBSERVATION_SCALE),)
    stack = None

    def __init__(self, actuator: Annotated[str, OneOf(*ACTUATORS)] = "speed") -> None:
        """``actuator``: the env's, as for Q-L's state."""
        self.actuator = actuator
        self.n_actions = len(CartPendulum(actuator=actuator).levels)

    @property
    def checkpoint_variant(self) -> str:
        """A shipped network fits the speed servo's actions only."""
        return "" if self.actuator == "speed" else self.actuator

    def encode(self, observation: np.ndarray) -> np.ndarray:
        """One observation as the network's input."""
        return ((observation - _OBSERVATION_CENTRE) / _OBSERVATION_SCALE).astype(np.float32, copy=False)

    def terminal(self, transition: Transition) -> bool:
        """Whether the TD target of ``transition`` stops there: never before the episode's end (a fall's
        reset is not an end, as for Q-L)."""
        return transition.terminated
