"""Learned values stay finite: every numeric parameter of a shipped player is bounded, an update that would
make a Q-value or a network's gradient NaN or infinite is refused at that update (never a checkpoint that
no resume can load), and a stored checkpoint that does not load is named by the results file that holds it."""

from __future__ import annotations

import math
import sqlite3
import subprocess

import numpy as np
import pytest
import torch

from agents import registry
from agents.base import DivergenceError
from agents.dqn.config import DQNConfig
from agents.dqn.learner import DQNLearner
from agents.mprl.player import MPRLPlayer
from agents.parameters import Range
from agents.qlearning.table import QTable
from agents.tasks.pendulum import PendulumHandover, PendulumInput
from tests.helpers import ARENA, arena, arena_environment, refused, refused_process
from tournaments.competitions.checkpoints import checkpoint_bytes, restore_checkpoint
from tournaments.competitions.league import league_config, run_league
from tournaments.play.envs import make_pendulum_env
from tournaments.play.game import play_game
from tournaments.play.players import PlayerError
from tournaments.results.store import ResultStore


def _numeric_parameters() -> list[tuple[str, str, object]]:
    """(world, player, parameter) for every int and float parameter of the shipped players."""
    return [
        (world, found.name, parameter)
        for world in registry.WORLDS
        for found in registry.entries(world)
        if found.name in registry.BUILTIN_AGENTS[world]
        for parameter in found.parameters
        if parameter.kind in (int, float)
    ]


def test_every_numeric_parameter_of_a_shipped_player_is_bounded_on_both_sides() -> None:
    unbounded = [
        f"{world} {name} {parameter.name}"
        for world, name, parameter in _numeric_parameters()
        if not any(isinstance(c, Range) and c.low is not None and c.high is not None for c in parameter.constraints)
    ]
    assert unbounded == []


@pytest.mark.parametrize(
    ("spec", "words"),
    [
        ("mprl(r_agree=1e308,pretrained=false)", ["r_agree=1e+308 is out of range", "[-1, 1]"]),
        ("mprl(r_disagree=-2)", ["r_disagree=-2.0 is out of range"]),
        ("mpc(speed_weight=1e308)", ["speed_weight=1e+308 is out of range", "[1e-06, 1000000]"]),
    ],
)
def test_values_that_overflow_a_learner_or_the_mpc_cannot_be_asked_for(spec: str, words: list[str]) -> None:
    result = arena("pendulum", "--agents", spec, "--episodes", "1", "--seeds", "1", "--max-steps", "10")
    refused(result, *words)


def test_the_mpc_solves_at_both_ends_of_its_speed_weight() -> None:
    observation = np.array([170.0, 10.0, 0.0, 0.0])
    for actuator in ("speed", "authors"):
        for weight in (1e-6, 1e6):
            agent = registry.create(f"mpc(speed_weight={weight},actuator={actuator})", world="pendulum")
            assert 0 <= agent.act(observation) < 5


def test_an_update_that_would_make_a_q_value_infinite_is_refused_and_writes_nothing() -> None:
    table = QTable(3, alpha=1.0, gamma=1.0, owner="mprl")
    assert table.update((0,), 1, 1e308, None) == 1e308
    with pytest.raises(DivergenceError, match=r"mprl: update 2 of its Q-table would make Q\(\(1,\), 1\) inf"):
        table.update((1,), 1, 1e308, (0,))
    assert len(table) == 1 and table.values((0,)).tolist() == [0.0, 1e308, 0.0]
    with pytest.raises(DivergenceError, match="nan"):
        table.update((0,), 1, math.nan, None)
    assert table.values((0,))[1] == 1e308


def test_a_diverging_mprl_stops_at_that_update_and_its_checkpoint_still_loads() -> None:
    """``r_agree=1e308`` (built past the spec's check) overflows within the first episode: the game stops
    there, naming the player, the step and the update, and the player's checkpoint holds the last finite
    table, which a new player loads."""
    agent = MPRLPlayer(PendulumHandover(), r_agree=1e308, alpha=1.0, gamma=1.0)
    env = make_pendulum_env(1000, "speed", "inverted")
    try:
        said = r"right player mprl raised DivergenceError: mprl: update \d+ of its Q-table would make Q\(.*\) inf"
        with pytest.raises(PlayerError, match=said + r".* in act\(\) at step \d+"):
            play_game(env, {"right": agent}, 0, seeds={"right": 0})
    finally:
        env.close()
    fresh = MPRLPlayer(PendulumHandover())
    restore_checkpoint(fresh, checkpoint_bytes(agent))
    assert len(fresh.q) == len(agent.q) > 0


def test_a_stored_checkpoint_that_does_not_load_is_named_by_its_results_file(tmp_path) -> None:
    db = tmp_path / "p.sqlite"
    config = league_config(["ql"], episodes=3, seeds=1, seed=0, max_steps=50)

    def stop(*_: object) -> None:
        raise KeyboardInterrupt

    with ResultStore(db) as store, pytest.raises(KeyboardInterrupt):
        run_league(config, store, on_episode=stop)
    with sqlite3.connect(db) as connection:
        assert connection.execute("UPDATE checkpoint SET data = x'00'").rowcount == 1
    connection.close()
    result = arena("pendulum", "--agents", "ql", "--episodes", "3", "--seeds", "1", "--max-steps", "50", "--db", db)
    refused(result, f"the checkpoint of ql in run 1 of league 1 of {db}")
    assert "arena-checkpoint-" not in result.output


def test_a_dqn_update_with_non_finite_gradients_is_refused_before_its_step() -> None:
    config = DQNConfig(hidden=8, history=1, batch_size=2, learning_starts=0, train_every=1)
    learner = DQNLearner(PendulumInput(), config)
    before = [parameter.detach().clone() for parameter in learner.network.parameters()]
    states = torch.zeros((2, 1, 4))
    with pytest.raises(
        DivergenceError, match=r"dqn: update 1 \(env step 2\) has NaN or infinite gradients of 1\.0\.weight"
    ):
        learner.record(states, [0, 1], states, [math.nan, math.nan], [False, False], [False, False])
    assert all(torch.equal(a, b) for a, b in zip(before, learner.network.parameters(), strict=True))


DIVERGING = '''
from agents.mprl.player import MPRLPlayer
from agents.tasks.pendulum import PendulumHandover


class DivergingPlayer(MPRLPlayer):
    """MPRL with a shaping reward past what the spec allows: its Q-values overflow in the first episode."""

    name = "diverging"
    tasks = {"pendulum": PendulumHandover}
    world_defaults = {}

    def __init__(self, task):
        super().__init__(task, r_agree=1e308, alpha=1.0, gamma=1.0)
'''


@pytest.mark.slow
def test_a_league_whose_player_diverges_stops_in_one_line_and_stores_no_checkpoint_of_it(tmp_path) -> None:
    plugins = tmp_path / "plugins"
    plugins.mkdir()
    (plugins / "diverging.py").write_text(DIVERGING)
    info = plugins / "diverging-0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: diverging\nVersion: 0\n")
    (info / "entry_points.txt").write_text("[arena.agents]\ndiverging = diverging:DivergingPlayer\n")
    db = tmp_path / "p.sqlite"
    args = ["pendulum", "--agents", "diverging", "--episodes", "2", "--seeds", "1", "--max-steps", "1000", "--db", db]
    completed = subprocess.run(
        [*ARENA, *map(str, args)], capture_output=True, text=True, env=arena_environment(plugins), timeout=300,
        check=False,
    )  # fmt: skip
    said = "diverging, run 1, episode 1: right player diverging raised DivergenceError: diverging: update"
    refused_process(completed, said, "of its Q-table would make", "in act() at step")
    with sqlite3.connect(db) as connection:
        assert connection.execute("SELECT count(*) FROM checkpoint").fetchone() == (0,)
    connection.close()
