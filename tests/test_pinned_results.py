"""Same seeds, same games: results measured before the code was re-layered (with the CLI commands in each
test's docstring) and kept as a regression test of the game loop, the players and the trainer."""

from __future__ import annotations

import pytest

from agents.entrants import resolve
from tournaments.competitions.league import league_config, run_league
from tournaments.competitions.training.config import training_config
from tournaments.competitions.training.loop import train
from tournaments.play.match import play_match
from tournaments.play.rules import GameRules
from tournaments.results.store import ResultStore

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses


@pytest.mark.parametrize(
    ("right", "left", "seed", "points", "timing", "expected"),
    [
        # the untrained greedy MPRL (a frozen MPRL keeps its ε = 0.01 since, and bare mprl is the shipped one):
        ("mprl(epsilon=0)@fresh", "cpu", 0, 5, "fair", ((5, 1), 4126)),  # arena play mprl vs cpu --points 5 --seed 0
        # two players, as the arena timed them before its fair timing (arena play ... --timing simultaneous):
        ("mpc", "tracker", 3, 5, "simultaneous", ((5, 0), 293)),  # arena play mpc vs tracker --points 5 --seed 3
        # the shipped DQN (python scripts/make_checkpoints.py pong_dqn_cpu pong_dqn_league pong_dqn_features):
        ("dqn", "tracker", 1, 3, "simultaneous", ((3, 0), 318)),  # arena play dqn vs tracker --points 3 --seed 1
        ("ql@fresh", "mpc", 2, 2, "simultaneous", ((0, 2), 99)),  # arena play ql vs mpc --points 2 --seed 2
        # the fair timing, from the power-on position (play_match's default openings):
        ("tracker", "mpc", 3, 5, "fair", ((1, 5), 5075)),
        ("dqn", "tracker", 1, 3, "fair", ((3, 2), 761)),
        ("ql@fresh", "mpc", 2, 2, "fair", ((0, 2), 100)),
    ],
)
def test_a_match_plays_the_pinned_game(right, left, seed, points, timing, expected):
    (game,) = play_match(resolve(right), resolve(left), 1, seed, rules=GameRules(points, timing=timing)).games
    assert ((game.points["right"], game.points["left"]), game.steps) == expected


def test_training_plays_the_pinned_first_three_episodes():
    """arena train mprl --vs cpu --episodes 3 --seed 0"""
    run = train(training_config("mprl", "cpu", episodes=3, steps=None, seed=0))
    assert [point.game_reward for point in run.curve] == [19, 20, 20]
    assert [point.steps for point in run.curve] == [8403, 8978, 8979]
    assert run.curve[-1].stats["q_states"] == 952 and run.curve[-1].stats["mpc_solves"] == 956


def test_a_league_plays_the_pinned_episodes(tmp_path):
    """arena pendulum --agents mprl,ql,mpc --episodes 2 --seeds 1 --seed 0"""
    with ResultStore(tmp_path / "league.db") as store:
        result = run_league(league_config(["mprl", "ql", "mpc"], 2, 1, 0, 1000), store)
    episodes = {p.spec: [(e.reward, e.band_steps, e.violations, e.falls) for e in p.runs[0]] for p in result.players}
    assert episodes == {
        "mprl": [(146.0, 573, 155, 6), (766.0, 883, 46, 2)],
        "ql": [(180.0, 590, 104, 7), (796.0, 898, 28, 2)],
        "mpc": [(996.0, 998, 0, 0), (1000.0, 1000, 0, 0)],
    }
