"""The pendulum players: Q-L's discretisation, MPRL's handover and shaping, the OSQP MPC, DQN."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from agents import registry
from agents.base import CheckpointError, Transition
from agents.mpc.cartpole_qp import CartPoleQP, linearise
from agents.shipped import shipped_checkpoint
from agents.tasks.pendulum import ANGLE_EDGES, RATE_EDGES, PendulumHandover, PendulumState
from arena.core.errors import UserError
from arena.worlds.pendulum.env import CartPendulum
from arena.worlds.pendulum.physics import RAD, integrate, is_violation


def observation(theta: float, rate: float = 0.0, x: float = 0.0, speed: float = 0.0) -> np.ndarray:
    return np.array([theta, rate, x, speed], dtype=np.float32)


def test_registry_knows_the_pendulum_players_and_their_parameters():
    assert registry.names("pendulum") == ["dqn", "mpc", "mprl", "ql"]
    agent = registry.create("mprl(r_agree=0.3, r_disagree=-0.1, controller=mpc)@fresh", world="pendulum")
    assert (agent.r_agree, agent.r_disagree) == (0.3, -0.1) and agent.task.control is not None
    with pytest.raises(UserError, match="controller"):
        registry.create("mprl(controller=pid)", world="pendulum")
    with pytest.raises(UserError):
        registry.create("ql(beta=1)", world="pendulum")


def test_q_learning_state_bins_angle_rate_and_speed_level():
    task = PendulumState()
    assert task.state(observation(130.0)) == (0, 6, 2)
    assert task.state(observation(230.0, -500.0, 3.0, 2.4)) == (len(ANGLE_EDGES), 0, 4)
    assert task.state(observation(180.5, 7.0, speed=-1.1)) == (7, 7, 1)
    assert task.n_actions == 5 and len(task.state(observation(180.0))) == task.state_dim
    assert len(RATE_EDGES) + 1 == 12


def test_safety_rule_hands_over_outside_the_band_and_pushes_under_the_pole():
    task = PendulumHandover()
    assert task.model_action(observation(136.0)) is None and task.model_action(observation(224.0)) is None
    assert task.model_action(observation(135.0)) == 0  # full speed left (speeds[0] = -2 m/s)
    assert task.model_action(observation(225.0, 300.0)) == 4  # full speed right


def test_lookahead_hands_over_when_the_pole_is_about_to_leave_the_band():
    paper, early = PendulumHandover(), PendulumHandover(lookahead=0.7)
    falling = observation(170.0, -100.0)  # 0.7 s at -100 °/s ends at 100°, outside [135°, 225°]
    assert paper.model_action(falling) is None
    assert early.model_action(falling) == 0
    assert early.model_action(observation(170.0, 10.0)) is None  # calm: Q-L keeps the pole
    with pytest.raises(UserError, match="lookahead"):
        registry.create("mprl(lookahead=-1.0)", world="pendulum")


def test_mprl_controller_acts_outside_q_learning_inside_and_shapes_q():
    agent = registry.create("mprl(r_agree=0.5, r_disagree=-0.5)@fresh", world="pendulum")
    agent.reset(0)
    unsafe, next_unsafe = observation(130.0), observation(131.0, 50.0)
    assert agent.act(unsafe) == 0  # the rule, whatever Q-L would do
    state = agent.task.state(unsafe)
    q_action = agent._previous.ql_action
    agent.act(next_unsafe)  # the previous controller step is now shaped with r̄ or r̲
    shaped = agent.q.values(state)[0]
    expected = 0.7 * (0.5 if q_action == 0 else -0.5)
    assert shaped == pytest.approx(expected)
    agent.act(observation(180.0))
    assert agent._previous.mpc_action is None  # inside the band Q-L acts
    assert agent.stats()["mpc_share"] == pytest.approx(2 / 3)


def test_mprl_learns_the_env_reward_on_q_learning_steps():
    agent = registry.create("mprl@fresh", world="pendulum")
    agent.reset(0)
    inside = observation(180.0)
    action = agent.act(inside)
    agent.learn(Transition(inside, action, 1.0, observation(180.2), False, False))
    assert agent.q.values(agent.task.state(inside))[action] == pytest.approx(0.7)


def test_safety_rule_returns_a_slowly_falling_pole_into_the_band():
    env, task = CartPendulum(), PendulumHandover()
    state, steps = (0.0, 0.0, 134.0 * RAD, -50.0 * RAD), 0
    while (action := task.model_action(observation(state[2] / RAD, state[3] / RAD, state[0], state[1]))) is not None:
        state, steps = integrate(state, env.speeds[action], env.speed_gain), steps + 1
        assert steps < 100
    assert steps > 0 and not is_violation(state[2] / RAD)


def test_linear_model_has_the_upright_instability():
    a, b = linearise(CartPendulum())
    assert max(abs(np.linalg.eigvals(a))) > 1.02  # one unstable mode, e^(≈4.7 / s · 0.01 s)
    assert b[1, 0] > 0 and b[3, 0] < 0  # speeding the cart up to the right tips the pole left (smaller θ)


def test_mpc_equals_lqr_where_no_constraint_binds_and_saturates_far_out():
    mpc = CartPoleQP(CartPendulum())
    small = observation(181.0, 5.0, 0.1, 0.2)
    z0 = np.array([0.1, 0.2, 1.0 * RAD, 5.0 * RAD])
    assert mpc.speed(small) == pytest.approx(float(-(mpc.lqr_gain @ z0)[0]), abs=0.02)
    assert mpc.speed(observation(140.0, -100.0)) == pytest.approx(-2.0, abs=1e-2)
    assert mpc.fallbacks == 0 and mpc.solves == 2


def test_mpc_player_balances_without_a_single_violation():
    env, agent = CartPendulum(max_steps=1000), registry.create("mpc", world="pendulum")
    for seed in range(2):
        obs, _ = env.reset(seed=seed)
        agent.reset(seed)
        band = 0
        for _ in range(1000):
            obs, reward, _, truncated, info = env.step(agent.act(obs))
            band += reward > 0
        assert truncated and info["violations"] == 0 and info["falls"] == 0
        assert band > 950
        assert agent.stats() == {"qp_solves": 1000.0, "qp_fallbacks": 0.0}


def test_learned_q_table_round_trips_through_a_spec_checkpoint(tmp_path):
    env, agent = CartPendulum(max_steps=200), registry.create("ql@fresh", world="pendulum")
    obs, _ = env.reset(seed=3)
    agent.reset(3)
    for _ in range(200):
        action = agent.act(obs)
        next_obs, reward, terminated, truncated, _ = env.step(action)
        agent.learn(Transition(obs, action, reward, next_obs, terminated, truncated))
        obs = next_obs
    path = tmp_path / "ql.npz"
    agent.save(path)
    loaded = registry.create(f"ql@{path}", world="pendulum")
    assert len(loaded.q) == len(agent.q) > 10
    states = list(agent.q._rows)
    assert all(np.array_equal(agent.q.values(s), loaded.q.values(s)) for s in states)
    with pytest.raises(UserError):
        registry.create(f"mprl@{path}", world="pendulum")  # a Q-L table is not an MPRL checkpoint


def test_mprl_with_controller_mpc_and_pure_mpc_share_the_cart_pole_qp():
    handing = registry.create("mprl(controller=mpc)", world="pendulum").task.control
    pure = registry.create("mpc", world="pendulum").task
    assert type(handing) is type(pure) and isinstance(pure.qp, CartPoleQP)
    for theta in (130.0, 200.0, 230.0):
        assert handing.action(observation(theta, -40.0)) == pure.action(observation(theta, -40.0))


def test_ties_stay_stops_the_cart_and_the_pendulum_default_breaks_them_at_random():
    assert registry.create("ql(ties=stay)", world="pendulum").q.tie_action == 2  # speeds[2] = 0 m/s
    assert registry.create("ql", world="pendulum").q.tie_action is None
    assert registry.create("mprl", world="pendulum").q.tie_action is None


def run_pendulum(agent, steps: int, seed: int = 0) -> None:
    env = CartPendulum(max_steps=steps)
    obs, _ = env.reset(seed=seed)
    agent.reset(seed)
    for _ in range(steps):
        action = agent.act(obs)
        next_obs, reward, terminated, truncated, _ = env.step(action)
        if agent.training:
            agent.learn(Transition(obs, action, reward, next_obs, terminated, truncated))
        obs = next_obs


@pytest.fixture(scope="module")
def pendulum_dqn():
    """A pendulum DQN that has learned from a few hundred real transitions, and its weights before."""
    torch.manual_seed(0)
    spec = "dqn(learning_starts=64, batch_size=16, train_every=1, eps_steps=300)@fresh"
    agent = registry.create(spec, world="pendulum")
    before = {key: value.clone() for key, value in agent.core.network.state_dict().items()}
    run_pendulum(agent, 300)
    return agent, before


@pytest.mark.slow
def test_dqn_plays_the_pendulum_untrained_and_learns_from_real_transitions(pendulum_dqn):
    agent, before = pendulum_dqn
    assert agent.learns and agent.training and not agent.pretrained
    assert agent.config == {"mode": "features", "hidden": 128, "history": 1, "world": "pendulum"}
    assert agent.core.buffer[0]["observation"].shape == (1, 4)
    assert agent.core.steps == 300 and agent.core.updates == 300 - 64 + 1 and agent.epsilon < 0.1
    after = agent.core.network.state_dict()
    assert all(not torch.equal(before[key], after[key]) for key in before)
    actions = {agent.act(observation(theta, rate)) for theta in (150.0, 180.0, 210.0) for rate in (-50.0, 50.0)}
    assert actions <= set(range(5))
    defaults = registry.create("dqn", world="pendulum").settings
    assert (defaults.learning_starts, defaults.eps_steps) == (1_000, 20_000)


@pytest.mark.slow
def test_pendulum_dqn_checkpoints_fit_only_the_pendulum(pendulum_dqn, tmp_path):
    agent, _ = pendulum_dqn
    path = tmp_path / "dqn.pt"
    agent.save(path)
    loaded = registry.create(f"dqn@{path}", world="pendulum")
    states = agent.core.buffer[:100]["observation"]
    assert torch.equal(loaded.core.greedy_actions(states), agent.core.greedy_actions(states))
    with pytest.raises(CheckpointError, match="trained for pendulum, not for pong"):
        registry.create(f"dqn@{path}", world="pong")


def test_pong_checkpoints_are_refused_in_the_pendulum_and_the_other_way_round():
    pong, pendulum = shipped_checkpoint("pong", "dqn", "features"), shipped_checkpoint("pendulum", "dqn", "features")
    assert pong is not None and pendulum is not None and pong != pendulum
    with pytest.raises(CheckpointError, match="trained for pong, not for pendulum"):
        registry.create(f"dqn@{pong}", world="pendulum")
    with pytest.raises(CheckpointError, match="trained for pendulum, not for pong"):
        registry.create(f"dqn@{pendulum}", world="pong")
    assert registry.create("dqn", world="pendulum")._weights_from == str(pendulum)  # the bare name plays it
    with pytest.raises(CheckpointError, match="no shipped dqn checkpoint for pixels in pong"):
        registry.create("dqn(mode=pixels)")
