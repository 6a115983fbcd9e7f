"""SIGKILL a running ``arena pendulum --db`` and a running ``arena train``, rerun the same command, and get
what an uninterrupted run gets: both are stored as they go, with each learner's checkpoint."""

from __future__ import annotations

import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

from tournaments.competitions.league import league_config, run_league
from tournaments.competitions.training.config import training_config
from tournaments.competitions.training.loop import train
from tournaments.results.store import ResultStore

ROOT = Path(__file__).resolve().parents[1]
TIMEOUT_S = 120
ARENA = [sys.executable, "-m", "arena.cli.app"]


def _env() -> dict[str, str]:
    return os.environ | {"PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}


def _count(db: Path, table: str) -> int:
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as connection:
            return connection.execute(f"SELECT count(*) FROM {table}").fetchone()[0]
    except sqlite3.OperationalError:  # the file or its tables do not exist yet
        return 0


def _kill_once_stored(command: list[str], cwd: Path, db: Path, table: str) -> int:
    """Start ``command``, SIGKILL it as soon as ``table`` of ``db`` has a row; the rows that survived."""
    run = subprocess.Popen(command, cwd=cwd, env=_env(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + TIMEOUT_S
    try:
        while _count(db, table) == 0 and run.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
    finally:
        run.kill()
        run.wait()
    assert run.returncode == -signal.SIGKILL, "the run ended before it could be killed"
    return _count(db, table)


def _timeless(stats: dict[str, float]) -> dict[str, float]:
    """Statistics without the ones that time something (they differ from run to run)."""
    return {key: value for key, value in stats.items() if not key.endswith("_us")}


def test_a_killed_league_resumes_and_ends_as_an_uninterrupted_one(tmp_path):
    players, episodes, seeds = ["mprl", "ql"], 30, 2
    db = tmp_path / "league.db"
    args = ["pendulum", "--agents", ",".join(players), "--episodes", str(episodes), "--seeds", str(seeds)]
    survived = _kill_once_stored([*ARENA, *args, "--db", str(db)], tmp_path, db, "league_episode")
    assert 1 <= survived < len(players) * episodes * seeds, "the kill did not land mid-league"

    resumed = subprocess.run([*ARENA, *args, "--db", str(db)], cwd=tmp_path, env=_env(), capture_output=True, text=True)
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
    survived = _kill_once_stored(command, tmp_path, out / "results.sqlite", "curve_point")
    assert 1 <= survived < 4, "the kill did not land mid-run"
    assert not (out / "agent.ckpt").exists()

    resumed = subprocess.run(command, cwd=tmp_path, env=_env(), capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    assert "resuming" in resumed.stdout

    reference = train(training_config("mprl", "cpu", episodes=4, steps=None, seed=0, points_to_win=3))
    with ResultStore(out / "results.sqlite", readonly=True) as store:
        (training,) = store.trainings()
        curve = store.curve(training)

    def rows(points):
        return [(p.kind, p.episode, p.step, p.game_reward, p.points, p.steps, _timeless(p.stats)) for p in points]

    assert rows(curve) == rows(reference.curve)
    assert (out / "agent.ckpt").stat().st_size > 0 and (out / "curve.csv").read_text().count("\n") == 5
