"""The results file is one file: a run whose file is moved or replaced stops before it writes more, a symlink
to the file shares its lock, a device or FIFO is refused before SQLite opens it, and no report output may be
one of the files kept beside it."""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import time
from pathlib import Path

import pytest

from tests.helpers import (
    ARENA,
    KILL_TIMEOUT_S,
    ONE_QUICK_GAME,
    arena,
    arena_environment,
    copy_of,
    count_rows,
    refused,
    refused_process,
)
from tournaments.play.rules import GameRules
from tournaments.results.configs import TournamentConfig
from tournaments.results.leases import RunBusyError
from tournaments.results.store import ResultStore

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses

# 12 matches of 3 points, one at a time: long enough to move the file after the first is stored
LONG_TOURNAMENT = ["tournament", "--agents", "tracker,random,cpu", "--games", "2", "--points", "3", "--workers", "1"]


def _started(db: Path) -> subprocess.Popen:
    """``arena tournament`` into ``db`` in another process, once its first match is stored."""
    run = subprocess.Popen(
        [*ARENA, *LONG_TOURNAMENT, "--db", str(db)], cwd=db.parent, env=arena_environment(),
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    deadline = time.monotonic() + KILL_TIMEOUT_S
    while count_rows(db, "match") == 0 and run.poll() is None and time.monotonic() < deadline:
        time.sleep(0.02)
    assert run.poll() is None, "the tournament ended before its file could be moved"
    return run


@pytest.mark.parametrize("change", ["moved", "replaced"])
def test_a_results_file_moved_or_replaced_mid_run_stops_the_run_in_one_line(tmp_path: Path, change: str) -> None:
    db, elsewhere = tmp_path / "t.db", tmp_path / "elsewhere.db"
    run = _started(db)
    if change == "moved":
        db.rename(elsewhere)
    else:  # a copy of it put in its place: the same content, another file
        shutil.copy(db, tmp_path / "copy.db")
        os.replace(tmp_path / "copy.db", db)
    stored = count_rows(elsewhere if change == "moved" else db, "match")
    _, stderr = run.communicate(timeout=KILL_TIMEOUT_S)
    refused_process(subprocess.CompletedProcess(run.args, run.returncode, "", stderr), f"{db} was moved")
    if change == "moved":
        assert not db.exists()  # nothing written at the path: no new file made there
        assert stored <= count_rows(elsewhere, "match") <= stored + 1 < 12  # at most the match in flight
    else:
        assert count_rows(db, "match") == stored  # the file now at the path was never written


def test_a_symlink_to_a_results_file_shares_its_lock(tmp_path: Path) -> None:
    real, link = tmp_path / "real.db", tmp_path / "link.db"
    config = TournamentConfig(("tracker", "random"), 1, 0, GameRules(1, 1000), False)
    with ResultStore(real) as first:
        first.start(config)
        link.symlink_to(real)
        with ResultStore(link) as second, pytest.raises(RunBusyError, match="already being written"):
            second.start(config)
    assert not (tmp_path / "link.db.lock").exists()


def test_a_fifo_or_a_device_is_refused_before_sqlite_opens_it(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    for command in (["results", fifo], ["tournament", "--agents", "tracker,random", *ONE_QUICK_GAME, "--db", fifo]):
        completed = subprocess.run(
            [*ARENA, *map(str, command)], capture_output=True, text=True, env=arena_environment(), timeout=60,
            check=False,
        )  # fmt: skip  # another process: SQLite on a FIFO would block this one
        refused_process(completed, f"{fifo} is not a regular file")
    assert stat.S_ISFIFO(fifo.stat().st_mode)
    if os.geteuid() == 0:  # a null device of its own, in a folder of the test's
        device = tmp_path / "null"
        os.mknod(device, stat.S_IFCHR | 0o666, os.makedev(1, 3))
        refused(
            arena("pendulum", "--agents", "mpc", "--episodes", "1", "--seeds", "1", "--db", device), "not a regular"
        )
        assert sorted(path.name for path in tmp_path.iterdir()) == ["fifo", "null"]
    if Path("/dev/null").exists():  # checked only to be refused: nothing may be written beside it
        refused(arena("results", "/dev/null"), "/dev/null is not a regular file")


def test_a_report_output_may_not_be_a_file_kept_beside_the_results_file(results_db: Path, tmp_path: Path) -> None:
    db = copy_of(results_db, tmp_path)
    link = tmp_path / "link.db"
    link.symlink_to(db)
    (tmp_path / "t.db.lock").write_text("")
    for output, beside in (("--csv", "t.db.lock"), ("--json", "t.db-wal"), ("--json", "t.db-journal")):
        result = arena("results", link, output, tmp_path / beside, "--overwrite")
        refused(result, f"the results file's {beside} and {output} are the same file")
