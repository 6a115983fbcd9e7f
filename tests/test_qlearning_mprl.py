"""Q-learning's eq. 2, the sparse Q-table's file format, and Algorithm 1's r̄/r̲ rule, on a scripted task."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from agents.base import CheckpointError, Task, Transition
from agents.mprl.player import MPRLPlayer
from agents.mprl.step import Step, mprl_step
from agents.qlearning.player import QLearningPlayer
from agents.qlearning.table import QTable


@dataclass
class ScriptedTask(Task):
    """Observations are dicts {"s": state, "u": MPC action or None}; action 0 stays."""

    n_actions: int = 3
    state_dim: int = 2
    stay: int = 0

    def state(self, observation):
        return observation["s"]

    def model_action(self, observation):
        return observation["u"]


def test_q_update_matches_hand_computed_eq2():
    q = QTable(3, alpha=0.7, gamma=0.7)
    q.update((1, 1), 2, 1.0, None)  # 0.3*0 + 0.7*(1 + 0) = 0.7
    assert q.values((1, 1))[2] == pytest.approx(0.7)
    q.update((0, 0), 1, -1.0, (1, 1))  # 0.7*(-1 + 0.7*0.7) = -0.357
    assert q.values((0, 0))[1] == pytest.approx(-0.357)
    q.update((0, 0), 1, 0.5, (1, 1))  # 0.3*-0.357 + 0.7*(0.5 + 0.49) = 0.5859
    assert q.values((0, 0))[1] == pytest.approx(0.3 * -0.357 + 0.7 * 0.99)
    assert len(q) == 2


def test_greedy_breaks_ties_with_the_seeded_rng_and_prefers_the_best_action():
    q = QTable(3)
    draws = [q.greedy((9,), np.random.default_rng(seed)) for seed in range(30)]
    assert set(draws) == {0, 1, 2}
    assert draws == [q.greedy((9,), np.random.default_rng(seed)) for seed in range(30)]
    q.update((9,), 1, 1.0, None)
    assert {q.greedy((9,), np.random.default_rng(seed)) for seed in range(30)} == {1}


def test_agreeing_mpc_step_rewards_r_agree_and_disagreeing_one_r_disagree():
    task, rng = ScriptedTask(), np.random.default_rng(0)
    q = QTable(3)
    q.update((0, 0), 2, 1.0, None)  # Q-L prefers action 2 in state (0, 0)
    first = mprl_step(task, q, {"s": (0, 0), "u": 2}, None, rng, r_agree=0.1, r_disagree=-0.5)
    assert first == Step((0, 0), 2, 2) and first.applied == 2
    second = mprl_step(task, q, {"s": (5, 5), "u": 0}, first, rng, r_agree=0.1, r_disagree=-0.5)
    assert first.shaped is None and second.shaped == (0, 0)
    assert q.values((0, 0))[2] == pytest.approx(0.3 * 0.7 + 0.7 * 0.1)  # agreed: r̄

    disagreeing = Step((3, 3), ql_action=1, mpc_action=0)
    mprl_step(task, q, {"s": (5, 5), "u": 0}, disagreeing, rng, r_agree=0.1, r_disagree=-0.5)
    assert q.values((3, 3))[0] == pytest.approx(0.7 * -0.5)  # disagreed: r̲ on (s_{k-1}, u_{k-1})
    assert q.values((3, 3))[1] == 0


def test_no_shaping_without_a_model_or_after_a_q_learning_step():
    task, rng, q = ScriptedTask(), np.random.default_rng(0), QTable(3)
    after_ql = mprl_step(task, q, {"s": (1, 1), "u": 0}, Step((0, 0), 1, None), rng, 0.1, 0.0)
    no_model = mprl_step(task, q, {"s": (2, 2), "u": None}, Step((0, 0), 1, 1), rng, 0.1, 0.0)
    assert len(q) == 0 and after_ql.shaped is None and no_model.shaped is None
    assert after_ql.applied == 0 and no_model.mpc_action is None and no_model.applied == no_model.ql_action


def test_point_reward_reaches_only_the_scoring_step():
    agent = QLearningPlayer(ScriptedTask())
    agent.reset(0)
    for state in [(0, 0), (1, 1), (2, 2)]:
        action = agent.act({"s": state, "u": None})
        agent.learn(Transition({"s": state}, action, 0.0, {"s": (state[0] + 1,) * 2}, False, False))
    assert len(agent.q) == 0
    agent.learn(Transition({"s": (2, 2)}, action, 1.0, {"s": (3, 3)}, False, False))
    assert len(agent.q) == 1 and agent.q.values((2, 2))[action] == pytest.approx(0.7)


def test_mprl_agent_counts_controllers_and_frozen_agent_does_not_learn():
    agent = MPRLPlayer(ScriptedTask())
    agent.reset(1)
    for state, u in [((0, 1), 2), ((0, 1), 2), ((0, 1), None), ((9, 9), None)]:
        agent.act({"s": state, "u": u})
    assert agent.stats()["mpc_share"] == 0.5 and agent.stats()["ql_share"] == 0.5
    assert agent.stats()["ql_in_shaped_share"] == 0.5  # Q-L decided once in the shaped state (0, 1)
    assert len(agent.q) == 1
    frozen = MPRLPlayer(ScriptedTask())
    frozen.training = False
    frozen.reset(1)
    for u in [2, 2, 2]:
        frozen.act({"s": (0, 1), "u": u})
    assert len(frozen.q) == 0


def test_mprl_explores_with_epsilon_learning_or_frozen_and_only_learning_changes_q():
    def actions(agent: MPRLPlayer) -> set[int]:
        agent.reset(0)
        return {agent.act({"s": (0, 0), "u": None}) for _ in range(200)}

    assert actions(MPRLPlayer(ScriptedTask(), epsilon=0.5, ties="stay")) == {0, 1, 2}
    frozen = MPRLPlayer(ScriptedTask(), epsilon=0.5, ties="stay")
    frozen.training = False
    assert actions(frozen) == {0, 1, 2} and len(frozen.q) == 0  # the same policy, no Q update
    assert actions(MPRLPlayer(ScriptedTask(), epsilon=0.0, ties="stay")) == {0}


def test_save_load_round_trip_gives_identical_actions(tmp_path):
    agent = MPRLPlayer(ScriptedTask())
    agent.name = "mprl"
    agent.reset(3)
    for i in range(50):
        agent.act({"s": (i % 7, i % 3), "u": i % 3 if i % 2 else None})
        agent.learn(Transition(None, 0, 1.0 if i % 5 == 0 else 0.0, {"s": (i % 5, 0)}, False, False))
    path = tmp_path / "mprl.npz"
    agent.save(path)
    loaded = MPRLPlayer(ScriptedTask())
    loaded.name = "mprl"
    loaded.load(path)
    states = [(a, b) for a in range(7) for b in range(3)]
    assert all(np.array_equal(agent.q.values(s), loaded.q.values(s)) for s in states)
    agent.reset(4)
    loaded.reset(4)
    assert [agent.act({"s": s, "u": None}) for s in states] == [loaded.act({"s": s, "u": None}) for s in states]


def test_corrupt_or_mismatched_q_table_is_refused(tmp_path):
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"not a table")
    agent = QLearningPlayer(ScriptedTask())
    agent.name = "ql"
    with pytest.raises(CheckpointError, match="cannot read"):
        agent.load(garbage)
    other = QLearningPlayer(ScriptedTask(n_actions=5))
    other.name = "ql"
    other.q.update((1, 1), 4, 1.0, None)
    other.save(tmp_path / "five.npz")
    with pytest.raises(CheckpointError, match="n_actions"):
        agent.load(tmp_path / "five.npz")
    agent.name = "mprl"
    with pytest.raises(CheckpointError, match="agent"):
        agent.load(tmp_path / "five.npz")
    with pytest.raises(CheckpointError, match="cannot read"):
        agent.load(tmp_path / "missing.npz")
