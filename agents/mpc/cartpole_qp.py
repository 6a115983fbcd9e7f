"""Linear MPC for the cart-pendulum (the paper's eq. 1 with the cart-pole linearised about upright),
solved with OSQP.

The model is the env's own one-step map (:meth:`arena.worlds.pendulum.env.CartPendulum.advance`, through
its actuator, without the authors' kick) linearised by central finite differences at the upright
equilibrium (x, ẋ, θ, θ̇) = (0, 0, π, 0) with the command as input: z_{k+1} = A·z_k + B·v_k,
z = (x, ẋ, θ − π, θ̇). The input v is the command in units of ``scale``: with the speed servo the speed in
m/s (scale 1); with the authors' force actuator the force as a share of its 125 N (scale 125 N), so R
weighs a share of full force as it weighs a m/s of speed. Over a horizon of T steps the QP is::

    min  Σ_{k=1..T−1} z_kᵀ Q z_k + z_Tᵀ P z_T + Σ_{k=0..T−1} R·v_k²
    s.t. z_{k+1} = A z_k + B v_k,  z_0 = the measured state,
         |v_k| ≤ max command,  |θ_k − π| ≤ 45° − margin + s_k,  s_k ≥ 0   (k = 1..T)

with P the discrete-time LQR cost-to-go (so a short horizon still stabilises). The safety band
[135°, 225°] (less a margin) is a soft constraint: the slacks s_k cost ``violation_penalty``·s_k (an
exact penalty: the band holds whenever it can), so the QP stays feasible when the pole is already
outside it, which is when MPRL hands the MPC control (the cost also has 10⁻³·s_k² so that OSQP sees a
strictly convex problem). The QP is set up once; each step only the bounds of the first dynamics rows
change (``update(l=, u=)``) and OSQP warm-starts from the previous solution. Should OSQP stop without a
solution (its iteration limit) the saturated LQR law stands in (``fallbacks`` counts it). The first
command v_0 is applied as the nearest of the env's discrete levels.

The force actuator: the MPC gets a force model rather than its speed model with the speed mapped onto a
force, because a speed command says nothing about the force that would reach it (the servo that did so
is gone) while the force is what the env applies: its linearisation is the exact small-angle model of
the cart-pole the env integrates. The continuous F_0 (|F_0| ≤ 125 N) is applied as the nearer of
−125 N and +125 N, i.e. by its sign: the bang-bang actuator has no smaller force, so the MPC acts as a
relay on its own optimal command, and the pole chatters a degree or two about the MPC's trajectory.
"""

from __future__ import annotations

import math

import numpy as np
import osqp
import scipy.linalg
from scipy import sparse

from arena.worlds.pendulum.env import CartPendulum
from arena.worlds.pendulum.physics import SAFE_BAND, UPRIGHT


def linearise(env: CartPendulum, eps: float = 1e-6) -> tuple[np.ndarray, np.ndarray]:
    """(A, B) of the env's one-step map about upright, by central differences, with the env's command
    (a speed in m/s, or a force in N) as input."""

    def step(z: np.ndarray, v: float) -> np.ndarray:
        state = (z[0], z[1], z[2] + math.pi, z[3])
        x, x_dot, theta, theta_dot = env.advance(state, v)
        return np.array([x, x_dot, theta - math.pi, theta_dot])

    zero = np.zeros(4)
    a = np.column_stack([(step(zero + eps * e, 0.0) - step(zero - eps * e, 0.0)) / (2 * eps) for e in np.eye(4)])
    b = ((step(zero, eps) - step(zero, -eps)) / (2 * eps)).reshape(4, 1)
    return a, b


class CartPoleQP:
    """The QP of the module docstring for an env: the command (speed or force) the MPC applies in each
    state, and its nearest discrete action."""

    def __init__(
        self,
        env: CartPendulum,
        horizon: int = 20,
        weights: tuple[float, float, float, float] = (1.0, 1.0, 100.0, 1.0),
        speed_weight: float = 0.1,
        angle_margin: float = 5.0,
        violation_penalty: float = 1e3,
    ) -> None:
        self.levels = np.array(env.levels)
        self.scale = 1.0 if env.actuator == "speed" else float(np.abs(self.levels).max())
        self.max_command = float(self.levels.max()) / self.scale  # in units of scale
        self.horizon = horizon
        a, b = linearise(env)
        b = b * self.scale
        q, r = np.diag(weights), np.array([[speed_weight]])
        terminal = scipy.linalg.solve_discrete_are(a, b, q, r)
        self.lqr_gain = np.linalg.solve(r + b.T @ terminal @ b, b.T @ terminal @ a)
        self.a = a
        self.solver = osqp.OSQP()
        self.solver.setup(
            *self._qp(a, b, q, r, terminal, angle_margin, violation_penalty), warm_starting=True, verbose=False
        )
        self.solves = self.fallbacks = 0

    def _qp(self, a, b, q, r, terminal, margin, penalty):
        n, t = 4, self.horizon
        # variables: z_1..z_T (n·t), v_0..v_{T−1} (t), slacks s_1..s_T ≥ 0 of the angle limits (t)
        cost = sparse.block_diag(
            [sparse.kron(sparse.eye(t - 1), q), terminal, sparse.kron(sparse.eye(t), r), sparse.eye(t) * 1e-3]
        )
        linear = np.concatenate([np.zeros(n * t + t), np.full(t, penalty)])
        # dynamics rows: z_{k+1} − A z_k − B v_k = 0 (row block 0 has A z_0 on the right-hand side)
        states = sparse.eye(n * t) - sparse.kron(sparse.eye(t, k=-1), a)
        dynamics = sparse.hstack([states, -sparse.kron(sparse.eye(t), b), sparse.csc_matrix((n * t, t))])
        picks_angle = sparse.kron(sparse.eye(t), sparse.csr_matrix(([1.0], ([0], [2])), shape=(1, n)))
        slack = sparse.eye(t)
        upper_angle = sparse.hstack([picks_angle, sparse.csc_matrix((t, t)), -slack])  # φ_k − s_k ≤ limit
        lower_angle = sparse.hstack([picks_angle, sparse.csc_matrix((t, t)), slack])  # φ_k + s_k ≥ −limit
        boxes = sparse.hstack([sparse.csc_matrix((2 * t, n * t)), sparse.eye(2 * t)])  # |v_k| ≤ max, s_k ≥ 0
        matrix = sparse.vstack([dynamics, upper_angle, lower_angle, boxes], format="csc")
        limit = math.radians(SAFE_BAND[1] - UPRIGHT - margin)
        self._dynamics_rows = n * t
        self.lower = np.concatenate(
            [np.zeros(n * t), np.full(t, -np.inf), np.full(t, -limit), np.full(t, -self.max_command), np.zeros(t)]
        )
        self.upper = np.concatenate(
            [np.zeros(n * t), np.full(t, limit), np.full(t, np.inf), np.full(t, self.max_command), np.full(t, np.inf)]
        )
        return sparse.csc_matrix(cost), linear, matrix, self.lower, self.upper

    def speed(self, observation: np.ndarray) -> float:
        """The first command of the MPC solution for an env observation [θ°, θ̇°/s, x, ẋ], in the env's
        units: v_0 in m/s with the speed servo, F_0 in N with the force actuator."""
        z0 = np.array(
            [observation[2], observation[3], math.radians(observation[0]) - math.pi, math.radians(observation[1])]
        )
        first = self.a @ z0
        self.lower[:4] = first
        self.upper[:4] = first
        self.solver.update(l=self.lower, u=self.upper)
        result = self.solver.solve(raise_error=False)  # an unsolved QP falls back to LQR below
        self.solves += 1
        if result.info.status_val == osqp.SolverStatus.OSQP_SOLVED:
            return float(result.x[self._dynamics_rows]) * self.scale
        self.fallbacks += 1
        return float(np.clip(-(self.lqr_gain @ z0)[0], -self.max_command, self.max_command)) * self.scale

    def action(self, observation: np.ndarray) -> int:
        """The discrete level nearest to the MPC's first command (with the force actuator: its sign)."""
        return int(np.abs(self.levels - self.speed(observation)).argmin())

    def reset_stats(self) -> None:
        self.solves = self.fallbacks = 0
