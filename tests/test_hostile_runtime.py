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

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses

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


class Nap(Hostile):
    """Sleeps ``nap`` seconds in every act(), and notes its id in folder ``note`` at the first."""

    name: ClassVar[str] = "h-nap"

    def __init__(self, nap: float = 0.05, note: str = "") -> None:
        super().__init__()
        self.nap, self.note = nap, note

    def act(self, observation: Any) -> int:
        if self.note:
            (Path(self.note) / str(os.getpid())).touch()
        time.sleep(self.nap)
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
    for name, cls in (("stats", "Stats"), ("swallow", "Swallow"), ("nap", "Nap"), ("hangreset", "HangReset"),
                      ("print", "Print"), ("fork", "Fork"), ("thread", "Thread"))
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


SAID = {"str": "x = 'str'", "none": "x = None", "dict": "x = {'a': 1}", "object": "x = <object object at ",
        "infinite": "x = inf"}  # fmt: skip


def test_statistics_that_are_not_finite_numbers_fail_the_match_naming_the_key_and_the_file_stays_readable(
    tmp_path, plugins
):
    db = tmp_path / "t.db"
    done = arena(plugins, *tournament(db, ",".join(f"h-stats(kind={kind})" for kind in SAID)))
    assert done.returncode == 1 and "Traceback" not in done.stderr, done.stdout + done.stderr
    matches = stored(db)
    assert len(matches) == 20
    for (right, _left), (error, infrastructure) in matches.items():
        assert error is not None and not infrastructure
        kind = right.partition("kind=")[2].strip("()'") or "str"  # the default is left out of a spec
        said = SAID[kind]  # the right player's statistics are checked first
        assert f"PlayerError: right player h-stats returned {said}" in error, error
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


# -- time limits -----------------------------------------------------------------------------------------


def error_lines(done: subprocess.CompletedProcess) -> list[str]:
    return [line for line in done.stderr.splitlines() if line.startswith("error")]


def test_a_player_that_catches_every_exception_does_not_swallow_its_time_limit(plugins):
    done = arena(plugins, "play", "h-swallow", "vs", "random", "--points", "1", "--act-timeout", "1", timeout=60)
    assert done.returncode == 1 and "Traceback" not in done.stderr, done.stderr
    assert error_lines(done) == ["error: right player h-swallow took more than 1 s in act() at step 0"]


def test_a_reset_that_hangs_is_stopped_by_the_same_limit(plugins):
    done = arena(plugins, "play", "random", "vs", "h-hangreset", "--points", "1", "--act-timeout", "1", timeout=60)
    assert done.returncode == 1 and "Traceback" not in done.stderr, done.stderr
    assert error_lines(done) == ["error: left player h-hangreset took more than 1 s in reset() at step 0"]


def test_arena_play_has_a_match_limit(plugins):
    args = ["play", "h-nap(nap=0.5)", "vs", "random", "--points", "1", "--act-timeout", "0", "--match-timeout", "1"]
    done = arena(plugins, *args, timeout=60)
    assert done.returncode == 1 and "Traceback" not in done.stderr, done.stderr
    (line,) = error_lines(done)
    assert line.startswith("error: the match ran past its limit of 1 s at step "), line


def wait_for_note(process: subprocess.Popen, note: Path) -> None:
    deadline = time.monotonic() + 60
    while not list(note.iterdir()):
        assert time.monotonic() < deadline and process.poll() is None, process.communicate()
        time.sleep(0.02)


def test_the_time_a_command_is_stopped_does_not_count_against_a_player(tmp_path, plugins):
    """Stopped (SIGSTOP, as Ctrl-Z) longer than the act limit while the player is in act(), and continued."""
    note = tmp_path / "note"
    note.mkdir()
    args = ["play", f"h-nap(nap=0.05,note={note})", "vs", "random", "--points", "1", "--act-timeout", "1"]
    process = subprocess.Popen([*ARENA, *args], env=environment(plugins), cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        wait_for_note(process, note)
        for _ in range(2):
            os.kill(process.pid, signal.SIGSTOP)
            time.sleep(1.5)
            os.kill(process.pid, signal.SIGCONT)
            time.sleep(0.2)
        out, err = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == 0, out + err


def test_a_tournament_whose_driver_is_stopped_past_every_limit_fails_no_match(tmp_path, plugins):
    """The driver's process group held (SIGSTOP, as Ctrl-Z) longer than the match limit and the time the
    supervisor gives past it, while both workers are in act(), then continued."""
    db, note = tmp_path / "t.db", tmp_path / "note"
    note.mkdir()
    args = tournament(db, f"h-nap(nap=0.02,note={note}),random", "--workers", "2", "--act-timeout", "1",
                      "--match-timeout", "10")  # fmt: skip
    process = subprocess.Popen([*ARENA, *map(str, args)], env=environment(plugins), cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, start_new_session=True)  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while len(list(note.iterdir())) < 2:
            assert time.monotonic() < deadline and process.poll() is None, process.communicate()
            time.sleep(0.02)
        os.killpg(process.pid, signal.SIGSTOP)
        time.sleep(16)
        os.killpg(process.pid, signal.SIGCONT)
        out, err = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == 0, out + err
    assert [error for error, _ in stored(db).values()] == [None, None]


def test_a_worker_held_past_its_limit_is_an_infrastructure_failure_the_rerun_plays_again(tmp_path, plugins):
    db, note = tmp_path / "t.db", tmp_path / "note"
    note.mkdir()
    args = tournament(db, f"h-nap(nap=0.02,note={note}),random", "--match-timeout", "2")
    process = subprocess.Popen([*ARENA, *map(str, args)], env=environment(plugins), cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        wait_for_note(process, note)
        (worker,) = [int(path.name) for path in note.iterdir()]
        os.kill(worker, signal.SIGSTOP)  # held from outside, past its limit: the supervisor stops it
        out, err = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == 1, out + err
    held = {key: error for key, (error, infrastructure) in stored(db).items() if infrastructure}
    assert len(held) == 1 and "ran past its limit of 2.0 s while held (SIGSTOP)" in next(iter(held.values()))
    (line,) = [line for line in out.splitlines() if line.startswith("[") and "failed" in line]
    assert "failed: match " in line and "while held (SIGSTOP)" in line, line  # the progress line says why
    again = arena(plugins, *args)
    assert again.returncode == 0 and "1 of 2 matches already played" in again.stdout, again.stdout + again.stderr


# -- the output channel ----------------------------------------------------------------------------------


def test_a_player_s_prints_go_to_stderr_when_stdout_carries_json(tmp_path, plugins):
    played = arena(plugins, "play", "h-print", "vs", "random", "--points", "1", "--json", "-")
    assert played.returncode == 0, played.stderr
    assert json.loads(played.stdout)["match"]["right"] == "h-print"
    assert "a player's print" in played.stderr
    db = tmp_path / "t.db"  # a worker's prints too
    shown = arena(plugins, *tournament(db, "h-print,random"), "--json", "-")
    assert shown.returncode == 0, shown.stderr
    assert len(json.loads(shown.stdout)["standings"]) == 2 and "a player's print" in shown.stderr


def test_a_zero_width_terminal_still_shows_the_error(plugins):
    done = arena(plugins, "play", "nosuch", "vs", "random", COLUMNS="0")
    assert done.returncode == 2
    (line,) = error_lines(done)
    assert line.startswith("error: unknown pong agent 'nosuch'; known: cpu, dqn, "), done.stderr


def test_a_latin_1_stdout_gets_what_it_can_show_and_no_traceback(tmp_path, plugins):
    done = subprocess.run(
        [*ARENA, *map(str, tournament(tmp_path / "t.db", "tracker,random"))], capture_output=True,
        encoding="latin-1", timeout=120, env=environment(plugins, PYTHONIOENCODING="latin-1"), cwd=ROOT, check=False,
    )  # fmt: skip
    assert done.returncode == 0 and "Traceback" not in done.stderr, done.stderr
    assert "Bradley?Terry" in " ".join(done.stdout.split())


def test_a_closed_pipe_ends_the_run_quietly_and_keeps_what_it_stored(tmp_path, plugins):
    db = tmp_path / "t.db"
    process = subprocess.Popen([*ARENA, *map(str, tournament(db, "tracker,random,cpu"))], env=environment(plugins),
                               cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        assert process.stdout is not None and process.stdout.readline().startswith("tournament 1 in ")
        process.stdout.close()  # as `| head -1` does
        err = process.stderr.read() if process.stderr is not None else ""
        process.wait(timeout=120)
    finally:
        process.kill()
    assert process.returncode == 128 + signal.SIGPIPE, err
    assert [line for line in err.splitlines() if line and not line.startswith(("A.L.E", "[Powered"))] == [], err
    assert 1 <= len(stored(db)) <= 4 and all(error is None for error, _ in stored(db).values())


def test_an_error_line_escapes_control_characters(tmp_path, plugins):
    done = arena(plugins, "results", tmp_path / "x\x1b[2Jy\x07.sqlite")
    assert done.returncode == 2 and "\x1b" not in done.stderr and "\x07" not in done.stderr, done.stderr
    assert "x\\x1b[2Jy\\x07.sqlite" in done.stderr


def test_the_standings_so_far_show_a_player_without_games_as_unknown(tmp_path, plugins):
    done = arena(plugins, *tournament(tmp_path / "t.db", "tracker,random,cpu"), "--rating-interval", "1")
    assert done.returncode == 0, done.stderr
    (first,) = [line for line in done.stdout.splitlines() if line.startswith("standings after 1/4 matches")]
    assert "nan" not in done.stdout and "—" in first, first


# -- what a player leaves behind -------------------------------------------------------------------------


def running(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie, ended and not yet reaped by whoever adopted it, does not)."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()[0] != "Z"
    except OSError:
        return False


def forked(note: Path) -> list[int]:
    return [int(path.name) for path in note.iterdir()]


@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads process states in /proc")
def test_the_processes_a_player_forks_end_with_play_and_with_the_pool_s_workers(tmp_path, plugins):
    note = tmp_path / "play"
    note.mkdir()
    played = arena(plugins, "play", f"h-fork(note={note})", "vs", "random", "--points", "1")
    assert played.returncode == 0, played.stderr
    children = forked(note)
    assert len(children) == 1
    deadline = time.monotonic() + 10
    while any(map(running, children)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(map(running, children))
    note = tmp_path / "tournament"
    note.mkdir()
    done = arena(plugins, *tournament(tmp_path / "t.db", f"h-fork(note={note}),random"), "--workers", "2")
    assert done.returncode == 0, done.stderr
    children = forked(note)
    assert len(children) == 2
    deadline = time.monotonic() + 10
    while any(map(running, children)) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not any(map(running, children))


def test_arena_play_ends_with_its_game_when_a_player_left_a_thread_running(plugins):
    started = time.monotonic()
    played = arena(plugins, "play", "h-thread", "vs", "random", "--points", "1", timeout=50)
    assert time.monotonic() - started < 40
    assert played.returncode == 0, played.stderr
    assert "warning: 1 thread(s) a player started still run (h-thread); the command ends without them" in played.stderr
