"""What many test files share: the ``arena`` command line run in this process (Typer's runner) or in another
interpreter, the check that a command refused its input as the CLI should, and the files and rows a run
leaves behind."""

from __future__ import annotations

import os
import shlex
import shutil
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest
from click.testing import Result
from typer.testing import CliRunner

from arena.cli.app import app
from arena.core.files import PARTIAL

ROOT = Path(__file__).resolve().parents[1]
ARENA = [sys.executable, "-m", "arena.cli.app"]  # the command line of `arena` in another process
EMULATOR_BANNER = ("A.L.E: Arcade Learning Environment", "[Powered by Stella]")  # printed by ALE's C++ on fd 2
KILL_TIMEOUT_S = 120
ONE_QUICK_GAME = ["--games", "1", "--points", "1", "--workers", "1"]  # a tournament's options: one game of one point
TWO_JOBS_BATCH = """\
workers = 1

[[jobs]]
kind = "tournament"
name = "pair"
players = ["tracker", "random"]
points = 1

[[jobs]]
kind = "play"
name = "match"
players = ["tracker", "random"]
games = 2
points = 1
"""
runner = CliRunner()


def arena(*args: object, **kwargs: object) -> Result:
    """``arena ARGS`` run in this process; ``kwargs`` go to :meth:`CliRunner.invoke` (``env=`` for one)."""
    return runner.invoke(app, [str(arg) for arg in args], **kwargs)  # type: ignore[arg-type]


def refused(result: Result, *words: str) -> None:
    """Exit code 2 and one line on stderr, ``error: ...``, naming the problem; no traceback anywhere."""
    assert result.exit_code == 2, result.output
    assert result.stderr.count("\n") == 1 and result.stderr.startswith("error: "), result.stderr
    assert "Traceback" not in result.output
    for word in words:
        assert word in result.stderr, result.stderr


def refused_process(completed: subprocess.CompletedProcess, *words: str) -> None:
    """:func:`refused` for a command run in another process (whose emulator may print its banner)."""
    lines = [line for line in completed.stderr.splitlines() if line and not line.startswith(EMULATOR_BANNER)]
    assert completed.returncode == 2, completed.stderr
    assert len(lines) == 1 and lines[0].startswith("error: "), completed.stderr
    for word in words:
        assert word in lines[0], lines[0]


def arena_environment(*folders: Path) -> dict[str, str]:
    """This process's environment with the project, then ``folders``, first on ``PYTHONPATH``: what a
    command run in another interpreter needs to import the project (and plugins in ``folders``)."""
    paths = [str(ROOT), *map(str, folders), os.environ.get("PYTHONPATH")]
    return {**os.environ, "PYTHONPATH": os.pathsep.join(filter(None, paths))}


def plugin(folder: Path, name: str, source: str, entry: str) -> Path:
    """A real installed plugin: module ``name`` and a dist-info whose ``arena.agents`` entry points are
    ``entry`` (one a line)."""
    folder.mkdir(exist_ok=True)
    (folder / f"{name}.py").write_text(source)
    info = folder / f"{name}-0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0\n")
    (info / "entry_points.txt").write_text(f"[arena.agents]\n{entry}\n")
    return folder


def replace_stderr(completed: subprocess.CompletedProcess, stderr: str) -> subprocess.CompletedProcess:
    """``completed`` as if it had exited with code 2 and written ``stderr``: the part of a shell script's
    stderr that the command itself wrote, for :func:`refused_process`."""
    return subprocess.CompletedProcess(completed.args, 2, completed.stdout, stderr)


def cli(*args: object) -> str:
    """The command line of ``arena ARGS`` in another process, quoted for a shell script."""
    return " ".join(shlex.quote(str(part)) for part in (*ARENA, *args))


def in_mount_namespace(script: str, timeout: int = 300) -> subprocess.CompletedProcess:
    """Run a shell script as root in a private mount namespace, where it may mount a read-only folder or a
    tiny filesystem that nobody else sees; skips the test where that is not possible."""
    if os.name != "posix" or os.geteuid() != 0 or shutil.which("unshare") is None:
        pytest.skip("needs root and unshare for a private mount namespace")
    if subprocess.run(["unshare", "-m", "true"], capture_output=True, check=False).returncode != 0:
        pytest.skip("cannot create a mount namespace here")
    return subprocess.run(
        ["unshare", "-m", "sh", "-c", script], capture_output=True, text=True, timeout=timeout,
        env=arena_environment(), check=False, cwd=ROOT,
    )  # fmt: skip


def partials(folder: Path) -> list[Path]:
    """The temporary files of atomic writes under ``folder``."""
    return sorted(folder.rglob(f"*{PARTIAL}*"))


def copy_of(source: Path, folder: Path) -> Path:
    """A copy in ``folder`` of the results file or run folder ``source``, for a test that changes or damages
    it."""
    copy = folder / source.name
    (shutil.copytree if source.is_dir() else shutil.copy)(source, copy)
    return copy


def count_rows(db: Path, table: str) -> int:
    """The rows of ``table`` in the results file ``db``, read without writing; 0 before either exists."""
    try:
        with sqlite3.connect(f"file:{db}?mode=ro", uri=True) as connection:
            return connection.execute(f"SELECT count(*) FROM {table}").fetchone()[0]
    except sqlite3.OperationalError:  # the file or its tables do not exist yet
        return 0


def kill_once_stored(command: list[str], cwd: Path, db: Path, table: str) -> int:
    """Start ``command``, SIGKILL it as soon as ``table`` of ``db`` has a row; the rows that survived."""
    run = subprocess.Popen(
        command, cwd=cwd, env=arena_environment(), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    deadline = time.monotonic() + KILL_TIMEOUT_S
    try:
        while count_rows(db, table) == 0 and run.poll() is None and time.monotonic() < deadline:
            time.sleep(0.02)
    finally:
        run.kill()
        run.wait()
    assert run.returncode == -signal.SIGKILL, "the run ended before it could be killed"
    return count_rows(db, table)
