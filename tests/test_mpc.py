"""The ball model's intercept, the OSQP MPC (real solver), its fallback, and the paddle identification."""

from __future__ import annotations

import numpy as np
import osqp
import pytest

from agents.mpc import paddle_qp
from agents.mpc.paddle_qp import PaddleQP
from arena.worlds.pong.actions import DOWN, STAY, UP
from arena.worlds.pong.ball import BALL_Y_MAX, BALL_Y_MIN, predict_intercept, reflect
from arena.worlds.pong.paddle import PADDLE_GAIN, identify_gain, record_paddle
from arena.worlds.pong.perception import OWN_PADDLE_X


def simulate(x: float, y: float, vx: float, vy: float) -> tuple[float, int, int]:
    """Step eq. (4) one step at a time with explicit wall reflections (the reference for the closed form)."""
    steps = bounces = 0
    while x > OWN_PADDLE_X:
        remaining = min(1.0, (x - OWN_PADDLE_X) / -vx)
        x, y, steps = x + vx * remaining, y + vy * remaining, steps + 1
        while not BALL_Y_MIN <= y <= BALL_Y_MAX:
            y = 2 * BALL_Y_MAX - y if y > BALL_Y_MAX else 2 * BALL_Y_MIN - y
            vy, bounces = -vy, bounces + 1
    return y, steps, bounces


@pytest.mark.parametrize(
    ("ball", "bounces"),
    [
        ((60.0, 40.0, -2.0, 0.5), 0),
        ((60.0, 70.0, -2.0, 1.5), 1),
        ((70.0, 10.0, -1.0, -0.5), 1),
        ((70.0, 40.0, -1.0, 2.0), 2),
    ],
)
def test_intercept_matches_a_step_by_step_simulation(ball, bounces):
    expected_y, expected_steps, expected_bounces = simulate(*ball)
    hit = predict_intercept(*ball)
    assert expected_bounces == bounces
    assert hit.bounces == bounces
    assert hit.y == pytest.approx(expected_y)
    assert hit.steps == expected_steps


def test_no_intercept_when_the_ball_goes_away_and_reflect_is_identity_inside():
    assert predict_intercept(30.0, 40.0, 2.0, 1.0) is None
    assert reflect(33.0) == (33.0, 0)
    assert reflect(BALL_Y_MAX + 3.0) == (pytest.approx(BALL_Y_MAX - 3.0), 1)


@pytest.mark.parametrize(("paddle", "target", "action"), [(20.0, 60.0, UP), (60.0, 20.0, DOWN), (40.0, 41.0, STAY)])
def test_qp_moves_the_paddle_toward_the_intercept(paddle, target, action):
    mpc = PaddleQP(horizon=16)
    plan = mpc.plan(paddle, target, steps=10)
    assert plan is not None and np.all(np.abs(plan) <= 1.1)  # OSQP: eps_rel 1e-3 of |Ax| ~ 80
    assert np.allclose(plan[10:], 0, atol=0.1)  # frozen after T
    final = paddle + PADDLE_GAIN * plan.sum()
    assert abs(final - target) < 0.05 * abs(target - paddle) + 0.5
    assert mpc.action(paddle, target, steps=10) == action
    assert mpc.failures == 0


def test_a_short_horizon_limits_how_far_the_paddle_can_get_without_a_new_setup():
    mpc = PaddleQP(horizon=16)
    solver = mpc._solver
    plan = mpc.plan(10.0, 70.0, steps=2)  # two steps of at most k each
    assert mpc._solver is solver
    assert 10.0 + PADDLE_GAIN * plan.sum() == pytest.approx(10.0 + 2 * PADDLE_GAIN, abs=0.1)
    assert np.allclose(plan[:2], 1.0, atol=0.1)


def test_a_failed_solve_is_counted_and_falls_back_to_a_safe_action():
    mpc = PaddleQP(max_iter=1)  # OSQP stops after one iteration: not solved
    assert mpc.plan(20.0, 60.0, steps=10) is None
    assert mpc.action(20.0, 60.0, steps=10) == UP  # bang-bang towards the target
    assert mpc.action(40.0, 40.5, steps=10) == STAY
    assert mpc.failures == 3 and mpc.stats()["mpc_failures"] == 3


def test_the_compiled_solver_plans_bit_for_bit_as_osqps_python_interface(monkeypatch):
    """PaddleQP drives OSQP's compiled solver itself (paddle_qp._setup); osqp.OSQP, set up with the same problem
    and settings and sent the same vectors, is the reference: the same plans to the last bit, solve after
    warm-started solve (targets far apart and T changing every step, so many iterations and rho updates)."""
    problem: dict = {}
    setup = paddle_qp._setup

    def recording_setup(*arrays, **settings):
        problem.update(arrays=[array.copy() for array in arrays], settings=settings)
        return setup(*arrays, **settings)

    monkeypatch.setattr(paddle_qp, "_setup", recording_setup)
    mpc = PaddleQP(horizon=16)
    reference = osqp.OSQP(algebra="builtin")
    reference.setup(*problem["arrays"], **problem["settings"])
    rng = np.random.default_rng(0)
    for _ in range(300):
        plan = mpc.plan(rng.uniform(0, 80), rng.uniform(0, 80), int(rng.integers(0, 20)))
        reference.update(q=mpc._q, l=mpc._lower, u=mpc._upper)  # the vectors plan() sent
        result = reference.solve(raise_error=False)
        assert result.info.status_val in paddle_qp.SOLVED and plan is not None
        assert plan.tobytes() == result.x[16:].tobytes()
    assert mpc.solves == 300 and mpc.failures == 0


@pytest.mark.slow
def test_paddle_gain_identified_from_the_real_emulator_is_close_to_the_documented_one():
    heights, controls = record_paddle(steps=3000, seed=1)
    fit = identify_gain(heights, controls)
    assert fit.k == pytest.approx(PADDLE_GAIN, rel=0.15)
    assert 0.6 < fit.r2 < fit.inertia_r2 <= 1.0
