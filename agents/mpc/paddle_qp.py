"""Model Predictive Control of the own paddle as a QP solved with OSQP (the paper's "Implementing MPC").

Over a fixed horizon of N steps, with the paddle model y(t+1) = y(t) + k·u(t) (:mod:`arena.worlds.pong.paddle`),
the ball's intercept height r = y_ball(t+T) and its horizon T (:mod:`arena.worlds.pong.ball`), it solves

    minimise    Σ_{t=1..N} (y_t − r)²  +  ρ Σ_{t=0..N−1} u_t²
    subject to  y_{t+1} = y_t + k·u_t,  y_0 = measured paddle height,
                PADDLE_Y_MIN ≤ y_t ≤ PADDLE_Y_MAX,  −1 ≤ u_t ≤ 1,  u_t = 0 for t ≥ T.

Because the paddle stops moving after step T, y_N = y_T and the sum holds the paper's cost
‖y_ball(t+T) − y_paddle(t+T)‖² (weighted N − T + 1 times); the stage terms before T make the paddle get
there as early as it can and then wait (a paddle that arrives just in time misses, because the real
paddle has inertia), and the small effort term ρ (default 0.01) picks the gentlest of the plans that
arrive equally early. States and inputs are both variables and the dynamics equalities, so the problem
is sparse. It is set up **once**; every step changes only vectors: q (the target r), the bounds of the
first dynamics row (y_0) and the input bounds (which steps are frozen, i.e. T, clamped to N). OSQP
warm-starts from the previous solution.

The first control u_0 ∈ [−1, 1] becomes up (u_0 > deadzone), down (u_0 < −deadzone) or stay. A solve
that does not finish (infeasible, iteration limit...) is counted in :attr:`PaddleQP.failures` and
replaced by the safe bang-bang rule "move towards r unless within the dead-zone".
"""

from __future__ import annotations

import time

import numpy as np
import osqp
from osqp import ext_builtin
from scipy import sparse

from arena.worlds.pong.actions import DOWN, STAY, UP
from arena.worlds.pong.paddle import PADDLE_GAIN, PADDLE_Y_MAX, PADDLE_Y_MIN

SOLVED = (osqp.SolverStatus.OSQP_SOLVED, osqp.SolverStatus.OSQP_SOLVED_INACCURATE)


def _setup(
    cost: sparse.csc_matrix,
    q: np.ndarray,
    constraints: sparse.csc_matrix,
    lower: np.ndarray,
    upper: np.ndarray,
    **settings: float,
) -> ext_builtin.OSQPSolver:
    """OSQP's compiled solver, set up as ``osqp.OSQP().setup`` sets it up: the default settings, then
    ``settings`` (OSQP's own names); ``cost`` upper-triangular, both matrices CSC with sorted indices, the
    vectors float64 and finite.

    Why not keep ``osqp.OSQP``: per step its ``update`` clamps l and u to ±OSQP_INFTY (two new arrays and two module
    look-ups) and its ``solve`` copies every info field into a namespace and x, y and both infeasibility certificates
    into new arrays, Python that costs about as much as a warm-started solve (docs/results.md, "MPC latency", measures
    it). The compiled solver's ``update_data_vec`` and ``solve`` are the C calls that wrapper makes, so the iterates,
    and every plan, are the same (tests/test_mpc.py compares them bit for bit). The builtin algebra is the one the
    pinned games were played with (``osqp.OSQP`` would pick MKL or CUDA if installed)."""
    config = ext_builtin.OSQPSettings()
    ext_builtin.osqp_set_default_settings(config)
    for name, value in settings.items():
        setattr(config, name, value)
    m, n = constraints.shape
    return ext_builtin.OSQPSolver(ext_builtin.CSC(cost), q, ext_builtin.CSC(constraints), lower, upper, m, n, config)


class PaddleQP:
    """The QP of the module docstring, built once for ``horizon`` steps; :meth:`action` per decision."""

    def __init__(
        self,
        horizon: int = 16,
        gain: float = PADDLE_GAIN,
        effort: float = 0.01,
        deadzone: float = 0.5,
        max_iter: int = 4000,
    ) -> None:
        self.horizon, self.gain, self.deadzone = horizon, gain, deadzone
        n = horizon  # variables z = [y_1..y_N, u_0..u_{N-1}]
        cost = sparse.diags(np.r_[np.full(n, 2.0), np.full(n, 2.0 * effort)], format="csc")
        shift = sparse.eye(n, k=-1)  # y_{t+1} - y_t - k u_t = 0, row 0: y_1 - k u_0 = y_0
        dynamics = sparse.hstack([sparse.eye(n) - shift, -gain * sparse.eye(n)])
        constraints = sparse.vstack([dynamics, sparse.eye(2 * n)], format="csc")
        self._q = np.zeros(2 * n)
        self._lower = np.r_[np.zeros(n), np.full(n, PADDLE_Y_MIN), -np.ones(n)]
        self._upper = np.r_[np.zeros(n), np.full(n, PADDLE_Y_MAX), np.ones(n)]
        self._solver = _setup(
            cost,
            self._q,
            constraints,
            self._lower,
            self._upper,
            verbose=False,
            warm_starting=True,
            polishing=False,
            eps_abs=1e-3,
            eps_rel=1e-3,
            max_iter=max_iter,
            check_termination=10,  # warm-started solves converge in ~10 iterations; the default checks at 25
        )
        self.solves = self.failures = 0
        self.solve_seconds = 0.0

    def plan(self, paddle_y: float, target_y: float, steps: int) -> np.ndarray | None:
        """Solve for the controls u_0..u_{N−1} (None if OSQP did not solve); ``steps`` = T."""
        n, frozen_from = self.horizon, 2 * self.horizon + min(max(steps, 1), self.horizon)
        lower, upper, solver = self._lower, self._upper, self._solver
        self._q[:n] = -2.0 * target_y
        lower[0] = upper[0] = min(max(paddle_y, PADDLE_Y_MIN), PADDLE_Y_MAX)
        lower[2 * n : frozen_from] = -1.0
        upper[2 * n : frozen_from] = 1.0
        lower[frozen_from:] = upper[frozen_from:] = 0.0
        started = time.perf_counter()
        solver.update_data_vec(self._q, lower, upper)
        solver.solve()
        self.solve_seconds += time.perf_counter() - started
        self.solves += 1
        if solver.info.status_val not in SOLVED:
            self.failures += 1
            return None
        return solver.solution.x[n:]

    def action(self, paddle_y: float, target_y: float, steps: int) -> int:
        """The discrete action (stay/up/down) of the plan's first control, or the safe fallback."""
        plan = self.plan(paddle_y, target_y, steps)
        # fallback: full speed towards the target unless it lies within the dead-zone
        first = (target_y - paddle_y) / self.gain if plan is None else plan[0]
        if first > self.deadzone:
            return UP
        if first < -self.deadzone:
            return DOWN
        return STAY

    def stats(self) -> dict[str, float]:
        return {
            "mpc_solves": float(self.solves),
            "mpc_failures": float(self.failures),
            "mpc_solve_us": 1e6 * self.solve_seconds / max(1, self.solves),
        }

    def reset_stats(self) -> None:
        self.solves = self.failures = 0
        self.solve_seconds = 0.0
