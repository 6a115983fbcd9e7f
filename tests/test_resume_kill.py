"""SIGKILL a running ``arena pendulum --db`` and a running ``arena train``, rerun the same command, and get
what an uninterrupted run gets: both are stored as they go, with each learner's checkpoint."""

from __future__ import annotations

import subprocess

import pytest

from tests.helpers import ARENA, arena_environment, kill_once_stored
from tournaments.competitions.league import league_config, run_league
from tournaments.competitions.training.config import training_config
from tournaments.competitions.training.loop import train
from tournaments.play.rules import GameRules
from tournaments.results.store import ResultStore

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses


def _timeless(stats: dict[str, float]) -> dict[str, float]:
    """Statistics without the ones that time something (they differ from run to run)."""
    return {key: value for key, value in stats.items() if not key.endswith("_us")}


def test_a_killed_league_resumes_and_ends_as_an_uninterrupted_one(tmp_path):
    players, episodes, seeds = ["mprl", "ql"], 30, 2
    db = tmp_path / "league.db"
    args = ["pendulum", "--agents", ",".join(players), "--episodes", str(episodes), "--seeds", str(seeds)]
    command = [*ARENA, *args, "--db", str(db)]
    survived = kill_once_stored(command, tmp_path, db, "league_episode")
    assert 1 <= survived < len(players) * episodes * seeds, "the kill did not land mid-league"

    resumed = subprocess.run(command, cwd=tmp_path, env=arena_environment(), capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    assert "resuming the league" in resumed.stdout

    config = league_config(players, episodes, seeds, 0, 1000)
    with ResultStore(tmp_path / "reference.db") as store:
        reference = run_league(config, store)
    with ResultStore(db, readonly=True) as store:
        (league,) = store.leagues()
        result = store.league(league.id)

    def table(league_result):
        return [
            [[(e.reward, e.band_steps, e.violations, e.falls, _timeless(e.stats)) for e in run] for run in p.runs]
            for p in league_result.players
        ]

    assert table(result) == table(reference)
    assert [p.theta for p in result.players] == [p.theta for p in reference.players]


def test_a_killed_training_run_resumes_and_ends_as_an_uninterrupted_one(tmp_path):
    out = tmp_path / "run"
    command = [*ARENA, "train", "mprl", "--vs", "cpu", "--episodes", "4", "--points", "3", "--out", str(out)]
    survived = kill_once_stored(command, tmp_path, out / "results.sqlite", "curve_point")
    assert 1 <= survived < 4, "the kill did not land mid-run"
    assert not (out / "agent.ckpt").exists()

    resumed = subprocess.run(command, cwd=tmp_path, env=arena_environment(), capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    assert "resuming" in resumed.stdout

    reference = train(training_config("mprl", "cpu", episodes=4, steps=None, seed=0, rules=GameRules(3)))
    with ResultStore(out / "results.sqlite", readonly=True) as store:
        (training,) = store.trainings()
        curve = store.curve(training)

    def rows(points):
        return [(p.kind, p.episode, p.step, p.game_reward, p.points, p.steps, _timeless(p.stats)) for p in points]

    assert rows(curve) == rows(reference.curve)
    assert (out / "agent.ckpt").stat().st_size > 0 and (out / "curve.csv").read_text().count("\n") == 5
