"""The cart-pole of the paper's inverted pendulum: parameters, bands, the one-step map and the reward.

The cart-pole with cart friction, pole mass m = 0.209 kg, cart mass M = 0.711 kg, half pole length
l = 0.326 m, pole inertia I = 0.006 kg·m² about its centre, cart friction b = 0.1 N·s/m, g = 9.81 m/s²,
dt = 0.01 s, integrated with semi-implicit Euler (as Gymnasium's cartpole.py). With J = I + m·l²,
c = cos θ, s = sin θ (θ in radians) the Euler–Lagrange equations are::

    (M + m)·ẍ − m·l·c·θ̈ = F − b·ẋ − m·l·s·θ̇²
    −m·l·c·ẍ + J·θ̈      = −m·g·l·s

These are the ``"inverted"`` dynamics, whose θ = π is upright. The ``"authors"`` dynamics are the
equations of the authors' ``simulationPendulum.py`` (GIOVRUSSO/Control-Group-Code, folder MPRL), as they
are: Gymnasium's cart-pole form (a uniform rod, hence the 4/3, I unused) with b as friction at the pole's
pivot and none at the cart, and θ = 0 upright, so that their θ = π is the hanging, stable equilibrium.
With the same constants and p = (F + m·l·s·θ̇²)/(M + m)::

    θ̈ = (g·s − c·p − b·θ̇/(m·l)) / (l·(4/3 − m·c²/(M + m)))
    ẍ = p − m·l·c·θ̈/(M + m)

Both are integrated by the same semi-implicit Euler step (their code also adds ẍ·dt²/2 and θ̈·dt²/2 to
the positions, a term of order dt² that is left out).

Angles are in degrees where the env reports them, 0° = hanging down, 180° = upright with the inverted
dynamics (see :mod:`arena.worlds.pendulum.env`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

POLE_MASS, CART_MASS, HALF_LENGTH, POLE_INERTIA, FRICTION, GRAVITY, DT = 0.209, 0.711, 0.326, 0.006, 0.1, 9.81, 0.01
UPRIGHT = 180.0
REWARD_BAND = (175.0, 185.0)
SAFE_BAND = (135.0, 225.0)
FALL_BAND = (90.0, 270.0)
DEFAULT_MAX_STEPS = 1000
# The actuator of the authors' published code (GIOVRUSSO/Control-Group-Code, folder MPRL, mainPendulum.py):
# a bang-bang force of ±max_force = ±125 N, step_n = 450 steps an episode, and θ kicked by
# (random() − 0.5)·0.005 rad, i.e. U(−0.0025, 0.0025) rad, every step.
AUTHORS_FORCE, AUTHORS_MAX_STEPS, AUTHORS_KICK = 125.0, 450, 0.0025
RAD = math.pi / 180.0
TOTAL_MASS, POLE_ML = CART_MASS + POLE_MASS, POLE_MASS * HALF_LENGTH
PIVOT_INERTIA = POLE_INERTIA + POLE_ML * HALF_LENGTH  # J = I + m·l²


State = tuple[float, float, float, float]  # x (m), ẋ (m/s), θ (rad), θ̇ (rad/s)


def integrate(
    state: State, speed: float, speed_gain: float, friction: float = FRICTION, dynamics: str = "inverted"
) -> State:
    """One dt of the cart-pole (:func:`integrate_force`) with the velocity servo F = speed_gain·(speed − ẋ)
    driving the cart."""
    return integrate_force(state, speed_gain * (speed - state[1]), friction, dynamics)


def integrate_force(state: State, force: float, friction: float = FRICTION, dynamics: str = "inverted") -> State:
    """One dt of the cart-pole with ``force`` (N) applied to the cart: the module docstring's equations of
    ``dynamics`` (one of :data:`DYNAMICS`), semi-implicit Euler."""
    x, x_dot, theta, theta_dot = state
    x_acc, theta_acc = ACCELERATIONS[dynamics](state, force, friction)
    x_dot += DT * x_acc  # semi-implicit Euler: velocities first, positions with the new velocities
    theta_dot += DT * theta_acc
    return (x + DT * x_dot, x_dot, theta + DT * theta_dot, theta_dot)


def inverted_accelerations(state: State, force: float, friction: float) -> tuple[float, float]:
    """(ẍ, θ̈) of the inverted dynamics (the module docstring's Euler–Lagrange equations), b at the cart."""
    _, x_dot, theta, theta_dot = state
    sin, cos = math.sin(theta), math.cos(theta)
    cart_rhs = force - friction * x_dot - POLE_ML * sin * theta_dot * theta_dot
    pole_rhs = -POLE_ML * GRAVITY * sin
    det = TOTAL_MASS * PIVOT_INERTIA - POLE_ML * POLE_ML * cos * cos
    x_acc = (PIVOT_INERTIA * cart_rhs + POLE_ML * cos * pole_rhs) / det
    theta_acc = (POLE_ML * cos * cart_rhs + TOTAL_MASS * pole_rhs) / det
    return x_acc, theta_acc


def authors_accelerations(state: State, force: float, friction: float) -> tuple[float, float]:
    """(ẍ, θ̈) of the authors' dynamics (the module docstring's second equations), b at the pivot."""
    _, _, theta, theta_dot = state
    sin, cos = math.sin(theta), math.cos(theta)
    push = (force + POLE_ML * sin * theta_dot * theta_dot) / TOTAL_MASS
    reach = HALF_LENGTH * (4.0 / 3.0 - POLE_MASS * cos * cos / TOTAL_MASS)
    theta_acc = (GRAVITY * sin - cos * push - friction * theta_dot / POLE_ML) / reach
    return push - POLE_ML * cos * theta_acc / TOTAL_MASS, theta_acc


ACCELERATIONS: dict[str, Callable[[State, float, float], tuple[float, float]]] = {
    "inverted": inverted_accelerations,
    "authors": authors_accelerations,
}
DYNAMICS = tuple(ACCELERATIONS)  # the cart-pole's equations: the arena's inverted ones, or the authors'


def step_reward(theta: float) -> float:
    """+1 when θ (degrees) is in [175°, 185°], −1 otherwise (the paper's reward)."""
    return 1.0 if REWARD_BAND[0] <= theta <= REWARD_BAND[1] else -1.0


def is_violation(theta: float) -> bool:
    """Whether θ (degrees) is outside the safe region [135°, 225°]."""
    return not SAFE_BAND[0] <= theta <= SAFE_BAND[1]


def has_fallen(theta: float) -> bool:
    """Whether the pole is past 90° or 270° (degrees)."""
    return not FALL_BAND[0] <= theta <= FALL_BAND[1]


def energy(state: State) -> float:
    """Total mechanical energy (J) of a cart-pole state; zero potential at the pivot."""
    _, x_dot, theta, theta_dot = state
    kinetic = 0.5 * TOTAL_MASS * x_dot**2 - POLE_ML * math.cos(theta) * x_dot * theta_dot
    return kinetic + 0.5 * PIVOT_INERTIA * theta_dot**2 - POLE_ML * GRAVITY * math.cos(theta)
