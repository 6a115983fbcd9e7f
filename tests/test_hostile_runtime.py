"""What a player's own code can do to the run around it, tried with real plugins (a package with its entry
points on PYTHONPATH) in real ``arena`` processes: statistics that are not numbers, a time limit it catches,
a reset that hangs, prints on stdout, a child process or a thread it leaves behind; and the output channel
(``--json -``, a zero-width terminal, a Latin-1 stdout, a closed pipe) and the signals a terminal sends."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import time
from pathlib import Path

import pytest

from tests.helpers import ARENA, ROOT, arena_environment, plugin
from tournaments.results.store import ResultStore

HOSTILE = '''
import os
import threading
import time
from pathlib import Path
from typing import Any, ClassVar

from agents.base import Agent

VALUES = {"str": "str", "none": None, "dict": {"a": 1}, "object": object(), "infinite": float("inf")}


class Hostile(Agent):
    reads_pixels = False

    def act(self, observation: Any) -> int:
        return 0


class Stats(Hostile):
    """Returns the statistic x of the kind ``kind``."""

    name: ClassVar[str] = "h-stats"

    def __init__(self, kind: str = "str") -> None:
        super().__init__()
        self.kind = kind

    def stats(self) -> dict[str, Any]:
        return {"x": VALUES[self.kind]}


class Swallow(Hostile):
    """Sleeps ``nap`` seconds in act(), catching any Exception."""

    name: ClassVar[str] = "h-swallow"

    def __init__(self, nap: float = 3600.0) -> None:
        super().__init__()
        self.nap = nap

    def act(self, observation: Any) -> int:
        try:
            time.sleep(self.nap)
        except Exception:
            pass
        return 0


class HangReset(Hostile):
    """Sleeps in reset()."""

    name: ClassVar[str] = "h-hangreset"

    def reset(self, seed: int | None = None) -> None:
        time.sleep(3600)


class Print(Hostile):
    """Prints on every act()."""

    name: ClassVar[str] = "h-print"

    def act(self, observation: Any) -> int:
        print("a player's print")
        return 0


class Fork(Hostile):
    """Forks a child that sleeps, at its first act(), and notes its id in folder ``note``."""

    name: ClassVar[str] = "h-fork"

    def __init__(self, note: str = "") -> None:
        super().__init__()
        self.note, self.forked = note, False

    def act(self, observation: Any) -> int:
        if not self.forked:
            self.forked = True
            child = os.fork()
            if child == 0:
                time.sleep(3600)
                os._exit(0)
            (Path(self.note) / str(child)).touch()
        return 0


class Thread(Hostile):
    """Starts a thread that sleeps a minute, not a daemon, at its first act()."""

    name: ClassVar[str] = "h-thread"

    def act(self, observation: Any) -> int:
        if not any(thread.name == "h-thread" for thread in threading.enumerate()):
            threading.Thread(target=time.sleep, args=(60,), name="h-thread").start()
        return 0
'''
ENTRIES = "\n".join(
    f"h-{name} = hostile_runtime:{cls}"
    for name, cls in (("stats", "Stats"), ("swallow", "Swallow"), ("hangreset", "HangReset"), ("print", "Print"),
                      ("fork", "Fork"), ("thread", "Thread"))
)  # fmt: skip


@pytest.fixture(scope="module")
def plugins(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return plugin(tmp_path_factory.mktemp("plugins"), "hostile_runtime", HOSTILE, ENTRIES)


def environment(plugins: Path, **extra: str) -> dict[str, str]:
    return {**arena_environment(plugins), "COLUMNS": "200", **extra}


def arena(plugins: Path, *args: object, timeout: float = 120, **extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [*ARENA, *map(str, args)], capture_output=True, text=True, timeout=timeout, env=environment(plugins, **extra),
        cwd=ROOT, check=False,
    )  # fmt: skip


def tournament(db: Path, agents: str, *extra: object) -> list[object]:
    return ["tournament", "--agents", agents, "--games", "1", "--points", "1", "--db", db, "--workers", "1", *extra]


def stored(db: Path) -> dict[tuple[str, str], tuple[str | None, bool]]:
    with ResultStore(db, readonly=True) as store:
        return {m.key: (m.error, m.infrastructure) for m in store.matches(store.tournament().id)}


# -- statistics ------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["str", "none", "dict", "object", "infinite"])
def test_statistics_that_are_not_finite_numbers_fail_the_match_naming_the_key_and_the_file_stays_readable(
    tmp_path, plugins, kind
):
    db = tmp_path / "t.db"
    done = arena(plugins, *tournament(db, f"h-stats(kind={kind}),random"))
    assert done.returncode == 1 and "Traceback" not in done.stderr, done.stdout + done.stderr
    for error, infrastructure in stored(db).values():
        assert error is not None and not infrastructure
        assert "PlayerError: " in error and "player h-stats returned x = " in error, error
        assert "from stats(), not a finite number" in error
    shown = arena(plugins, "results", db)
    assert shown.returncode == 0 and "Traceback" not in shown.stderr, shown.stderr


def test_a_results_file_with_stored_statistics_that_are_not_numbers_is_read_and_says_so(tmp_path, plugins):
    db = tmp_path / "t.db"
    args = tournament(db, "tracker,random")
    assert arena(plugins, *args).returncode == 0
    with sqlite3.connect(db) as connection:  # as a damaged or tampered file, or one an older arena wrote
        connection.execute("""UPDATE game SET stats = '{"right": {"x": "str", "y": 1.5}, "left": null}'""")
    shown = arena(plugins, "results", db, "--stats")
    assert shown.returncode == 0 and "Traceback" not in shown.stderr, shown.stderr
    warnings = [line for line in shown.stderr.splitlines() if line.startswith("warning: ")]
    assert len(warnings) == 1 and "4 stored statistics are not numbers and are left out" in warnings[0], warnings
    assert "x = str" in warnings[0]
    again = arena(plugins, *args)  # the resume reads the file too
    assert again.returncode == 0 and "2 of 2 matches already played" in again.stdout, again.stdout + again.stderr
