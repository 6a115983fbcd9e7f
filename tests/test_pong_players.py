"""The Pong players on the real emulator: the handover condition, a short learning MPRL game, and the
save/load round trip of a trained MPRL through its spec."""

from __future__ import annotations

import numpy as np
import pytest

from agents import registry
from agents.base import CheckpointError
from agents.pong_task import PongDefence, PongState
from agents.qtable import QTable
from agents.spec import SpecError
from arena.worlds.pong.actions import STAY, UP
from arena.worlds.pong.ball import predict_intercept
from arena.worlds.pong.vs_cpu import PongVsCPU
from tournaments.competitions.training import train
from tournaments.play.match import play_match


def observation(ball_x, ball_y, vx, vy, paddle_y, visible=True):
    return {"features": np.array([ball_x, ball_y, vx, vy, float(visible), paddle_y, 40.0], dtype=np.float32)}


def test_state_is_the_papers_five_integers():
    assert PongState().state(observation(30.4, 20.6, -2.4, 1.6, 50.5)) == (30, 21, -2, 2, 50)


def test_handover_mpc_only_when_the_ball_comes_and_the_intercept_is_far():
    task = PongDefence(h_y=5.0)
    far = observation(60.0, 40.0, -2.0, 0.0, 20.0)  # intercept y = 40, paddle 20 away
    assert predict_intercept(60.0, 40.0, -2.0, 0.0).y == pytest.approx(40.0)
    assert task.model_action(far) is not None
    assert task.model_action(observation(60.0, 40.0, -2.0, 0.0, 36.0)) is None  # within H_y: Q-L
    assert task.model_action(observation(60.0, 40.0, 2.0, 0.0, 20.0)) is None  # going away: Q-L
    assert task.model_action(observation(60.0, 40.0, -2.0, 0.0, 20.0, visible=False)) is None
    assert PongDefence(h_y=25.0).model_action(far) is None


def test_bad_ties_value_is_a_spec_error():
    with pytest.raises(SpecError):
        registry.create("mprl(ties=sometimes)")


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    agent, curve = train("mprl", "cpu", episodes=1, seed=3, points_to_win=3)
    path = tmp_path_factory.mktemp("mprl") / "mprl.npz"
    agent.save(path)
    return agent, curve, path


def test_a_short_real_mprl_game_learns(trained):
    agent, curve, _ = trained
    assert len(curve) == 1 and max(curve[0].points, curve[0].opponent_points) == 3
    assert curve[0].game_reward == curve[0].points - curve[0].opponent_points
    assert len(agent.q) > 0 and curve[0].stats["q_states"] == len(agent.q)
    assert 0 < curve[0].stats["mpc_share"] < 1
    assert curve[0].stats["mpc_failures"] == 0


def test_save_load_round_trip_through_the_spec_gives_identical_actions(trained):
    agent, _, path = trained
    loaded = registry.create(f"mprl@{path}")
    assert len(loaded.q) == len(agent.q)
    env = PongVsCPU(points_to_win=1)
    obs, _ = env.reset(seed=5)
    agent.training = loaded.training = False
    agent.reset(7)
    loaded.reset(7)
    for _ in range(300):
        a, b = agent.act(obs), loaded.act(obs)
        assert a == b
        obs, _, terminated, truncated, _ = env.step(a)
        if terminated or truncated:
            break
    env.close()
    with pytest.raises(CheckpointError):
        registry.create(f"ql@{path}")  # saved by mprl


def test_pure_mpc_and_ql_play_a_real_point():
    for spec in ("mpc", "ql"):
        match = play_match(spec, "cpu", games=1, seed=0, points_to_win=1, learn=True)
        assert sum(match.games[0].points.values()) == 1
    assert np.isfinite(match.games[0].wall_s)


def test_ties_go_to_stay_unless_random_and_never_override_a_better_action():
    q = QTable(3, tie_action=STAY)
    assert {q.greedy((1,), np.random.default_rng(seed)) for seed in range(20)} == {STAY}
    q.update((1,), UP, 1.0, None)
    assert q.greedy((1,), np.random.default_rng(0)) == UP
    assert registry.create("mprl").q.tie_action == STAY
    assert registry.create("ql(ties=random)").q.tie_action is None
