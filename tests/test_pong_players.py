"""The Pong players on the real emulator: the handover condition, a short learning MPRL game, and the
save/load round trip of a trained MPRL through its spec."""

from __future__ import annotations

import numpy as np
import pytest

from agents import registry
from agents.base import CheckpointError
from agents.entrants import resolve
from agents.parameters import ParameterError
from agents.qlearning.table import QTable
from agents.tasks.pong import PongHandover, PongState
from arena.worlds.pong.actions import STAY, UP
from arena.worlds.pong.ball import predict_intercept
from arena.worlds.pong.vs_cpu import PongVsCPU
from tournaments.play.match import play_match
from tournaments.play.rules import GameRules


def observation(ball_x, ball_y, vx, vy, paddle_y, visible=True):
    return {"features": np.array([ball_x, ball_y, vx, vy, float(visible), paddle_y, 40.0], dtype=np.float32)}


def test_state_is_the_papers_five_integers():
    assert PongState().state(observation(30.4, 20.6, -2.4, 1.6, 50.5)) == (30, 21, -2, 2, 50)


def test_handover_mpc_only_when_the_ball_comes_and_the_intercept_is_far():
    task = PongHandover(h_y=5.0)
    far = observation(60.0, 40.0, -2.0, 0.0, 20.0)  # intercept y = 40, paddle 20 away
    assert predict_intercept(60.0, 40.0, -2.0, 0.0).y == pytest.approx(40.0)
    assert task.model_action(far) is not None
    assert task.model_action(observation(60.0, 40.0, -2.0, 0.0, 36.0)) is None  # within H_y: Q-L
    assert task.model_action(observation(60.0, 40.0, 2.0, 0.0, 20.0)) is None  # going away: Q-L
    assert task.model_action(observation(60.0, 40.0, -2.0, 0.0, 20.0, visible=False)) is None
    assert PongHandover(h_y=25.0).model_action(far) is None


def test_bad_ties_value_is_a_parameter_error():
    with pytest.raises(ParameterError, match="ties"):
        registry.create("mprl(ties=sometimes)")


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    agent = registry.create("mprl@fresh")
    game = play_match(
        resolve("mprl"), resolve("cpu"), games=1, seed=3, rules=GameRules(3), agents={"right": agent}
    ).games[0]
    path = tmp_path_factory.mktemp("mprl") / "mprl.npz"
    agent.save(path)
    return agent, game, path


def test_a_short_real_mprl_game_learns(trained):
    agent, game, _ = trained
    assert agent.training and max(game.points.values()) == 3
    stats = game.stats["right"]
    assert len(agent.q) > 0 and stats["q_states"] == len(agent.q)
    assert 0 < stats["mpc_share"] < 1
    assert stats["mpc_failures"] == 0 and stats["mpc_solves"] > 0


def test_save_load_round_trip_through_the_spec_gives_identical_actions(trained):
    agent, _, path = trained
    loaded = registry.create(f"mprl@{path}")
    assert len(loaded.q) == len(agent.q)
    env = PongVsCPU(obs_type="dict", points_to_win=1)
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
        match = play_match(resolve(spec), resolve("cpu"), games=1, seed=0, rules=GameRules(1), learn=True)
        assert sum(match.games[0].points.values()) == 1
    assert np.isfinite(match.games[0].wall_s)


def test_ties_go_to_stay_unless_random_and_never_override_a_better_action():
    q = QTable(3, tie_action=STAY)
    assert {q.greedy((1,), np.random.default_rng(seed)) for seed in range(20)} == {STAY}
    q.update((1,), UP, 1.0, None)
    assert q.greedy((1,), np.random.default_rng(0)) == UP
    assert registry.create("mprl").q.tie_action == STAY
    assert registry.create("ql(ties=random)").q.tie_action is None


def test_pure_mpc_and_mprls_handover_run_the_same_mpc_step():
    approach, come = observation(60.0, 40.0, -2.0, 0.0, 20.0), observation(58.0, 40.0, -2.0, 0.0, 28.0)
    handing, pure = PongHandover(h_y=5.0).control, registry.create("mpc").task
    assert type(handing) is type(pure)
    assert handing.handover(observation(60.0, 40.0, 2.0, 0.0, 12.0), 5.0) is None  # going away: no solve...
    pure.action(observation(60.0, 40.0, 2.0, 0.0, 12.0))
    assert handing.qp.solves == 0 and pure.qp.solves == 1
    # ...but the paddle is coasted on every call, so after the same observations both decide alike
    assert handing.handover(approach, 5.0) == pure.action(approach)
    assert handing.handover(come, 5.0) == pure.action(come) == UP
