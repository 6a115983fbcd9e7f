"""SIGKILL a running ``arena tournament``, rerun it, and get the store an uninterrupted run gets."""

from __future__ import annotations

import signal
import sqlite3
import subprocess
import time
from pathlib import Path

import pytest

from tests.helpers import ARENA, arena_environment, count_rows
from tournaments.competitions.executors import LocalExecutor
from tournaments.competitions.roundrobin import run_tournament
from tournaments.competitions.schedule import schedule
from tournaments.play.openings import TOURNAMENT
from tournaments.play.rules import GameRules
from tournaments.results.configs import TournamentConfig

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses

PLAYERS = ("random", "tracker", "cpu")
# what the command below plays: its default openings, no sticky actions
CONFIG = TournamentConfig(PLAYERS, games=1, seed=7, rules=GameRules(2, 20_000, TOURNAMENT, 0.0, "fair"), learn=False)
COMMAND = [*ARENA, "tournament", "--agents", ",".join(PLAYERS), "--games", "1",
           "--seed", "7", "--points", "2", "--workers", "2"]  # fmt: skip
TIMEOUT_S = 60


def rows(db: Path) -> list[tuple]:
    """Every stored match and game, wall times and finish times left out."""
    with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as connection:
        return connection.execute(
            "SELECT tournament_id, right_spec, left_spec, seed, error, game_index, right_points, left_points,"
            " game_reward, steps, truncated, stats FROM match LEFT JOIN game ON game.match_id = match.id"
            " ORDER BY right_spec, left_spec, game_index"
        ).fetchall()


def descendants(pid: int) -> set[int]:
    """The processes ``pid`` started, and theirs (Linux /proc)."""
    try:
        tasks = list(Path(f"/proc/{pid}/task").iterdir())
        children = {int(child) for task in tasks for child in (task / "children").read_text().split()}
    except FileNotFoundError:  # it ended meanwhile
        return set()
    return children.union(*map(descendants, children))


def running(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(") ", 1)[1][0] != "Z"
    except FileNotFoundError:
        return False


def test_sigkill_then_rerun_stores_what_an_uninterrupted_run_stores(tmp_path):
    env = arena_environment()
    db = tmp_path / "killed.db"
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    run = subprocess.Popen([*COMMAND, "--db", str(db)], cwd=tmp_path, env=env, **quiet)
    deadline = time.monotonic() + TIMEOUT_S
    try:
        while count_rows(db, "match") == 0 and run.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
        workers = descendants(run.pid)
    finally:
        run.kill()  # SIGKILL, as soon as the first match is committed
        run.wait()
    survived = rows(db)
    total = len(schedule(CONFIG))
    assert run.returncode == -signal.SIGKILL
    assert 1 <= len({row[1:3] for row in survived}) < total, "the kill did not land mid-tournament"
    while any(map(running, workers)) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert workers and not any(map(running, workers)), "the pool's processes outlived their killed driver"

    resumed = subprocess.run([*COMMAND, "--db", str(db)], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert resumed.returncode == 0, resumed.stderr
    assert "matches already played" in resumed.stdout

    reference = tmp_path / "reference.db"
    run_tournament(reference, CONFIG, LocalExecutor(workers=1))  # in this process
    final = rows(db)
    assert final == rows(reference)
    assert set(survived) <= set(final)
    assert len({row[1:3] for row in final}) == total
    assert len(final) == len(set(final)) == sum(task.games for task in schedule(CONFIG))
