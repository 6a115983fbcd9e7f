"""Supervised runs, tried as a hostile player would: real ``arena`` processes, the real emulator and SQLite
file, a real plugin (a package with its entry point on PYTHONPATH) whose ``act()`` ends its process, hangs,
raises or answers nonsense, real ``kill -9`` of a worker and real SIGINT/SIGTERM to the process group."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from collections.abc import Callable
from contextlib import suppress
from pathlib import Path

import pytest

from arena.cli.app import app
from arena.core.signals import Interrupted
from tests.helpers import ARENA, ROOT, arena_environment, plugin, runner
from tournaments.results.records import CurvePoint
from tournaments.results.store import ResultStore

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses

HOSTILE = '''
import os
import signal
import time
from pathlib import Path
from typing import Any, ClassVar

from agents.base import Agent


class HostilePlayer(Agent):
    """Stays for ``after`` steps, then does what ``mode`` says."""

    name: ClassVar[str] = "hostile"
    reads_pixels = False

    def __init__(self, mode: str = "stay", after: int = 0, note: str = "") -> None:
        super().__init__()
        self.mode, self.after, self.note, self.steps = mode, after, note, 0

    def act(self, observation: Any) -> Any:
        self.steps += 1
        if self.steps <= self.after:
            return 0
        if self.note:  # a folder: the process that got here says so
            (Path(self.note) / str(os.getpid())).touch()
        if self.mode == "exit":
            os._exit(3)
        if self.mode == "sleep":
            time.sleep(3600)
        if self.mode == "spin":
            while True:
                pass
        if self.mode == "native":  # stuck where no alarm reaches it, as in a C call that never returns
            signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGALRM})
            time.sleep(3600)
        if self.mode == "raise":
            raise ValueError("boom")
        if self.mode == "systemexit":
            raise SystemExit(0)
        if self.mode == "keyboard":
            raise KeyboardInterrupt
        return {"seven": 7, "none": None, "float": 1.7}.get(self.mode, 0)
'''


@pytest.fixture(scope="module")
def hostile(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return plugin(tmp_path_factory.mktemp("plugins"), "hostile", HOSTILE, "hostile = hostile:HostilePlayer")


def command(*args: object) -> list[str]:
    return [*ARENA, *map(str, args)]


def environment(plugins: Path | None) -> dict[str, str]:
    return {**arena_environment(*([plugins] if plugins is not None else [])), "COLUMNS": "200"}


def arena(*args: object, plugins: Path | None = None, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run(
        command(*args), capture_output=True, text=True, timeout=timeout, env=environment(plugins), cwd=ROOT,
        check=False,
    )  # fmt: skip


def tournament(db: Path, agents: str, *extra: object) -> list[object]:
    return ["tournament", "--agents", agents, "--games", "1", "--points", "1", "--db", db, *extra]


def matches(db: Path) -> dict[tuple[str, str], tuple[str | None, bool]]:
    with ResultStore(db, readonly=True) as store:
        return {m.key: (m.error, m.infrastructure) for m in store.matches(store.tournament().id)}


def test_a_player_that_ends_its_worker_fails_that_match_only_and_the_rerun_retries_only_it(tmp_path, hostile):
    db = tmp_path / "t.db"
    args = tournament(db, "random,tracker,hostile(mode=exit)", "--workers", "2", "--max-steps", "300")
    first = arena(*args, plugins=hostile)
    assert first.returncode == 1, first.stdout + first.stderr
    assert "Traceback" not in first.stdout + first.stderr
    stored = matches(db)
    assert len(stored) == 6
    failed = {key: error for key, (error, infrastructure) in stored.items() if error is not None}
    assert set(failed) == {key for key in stored if "hostile(mode=exit)" in key}
    for (right, left), error in failed.items():
        assert error == f"worker exited with code 3 during match {right} vs {left}"
        assert stored[right, left][1]  # an infrastructure failure: the rerun plays it again
    again = arena(*args, plugins=hostile)
    assert again.returncode == 1 and "2 of 6 matches already played" in again.stdout, again.stdout


def waiting(process: subprocess.Popen, note: Path, count: int) -> list[int]:
    """The ids of the processes that noted themselves in folder ``note``, once ``count`` have."""
    deadline = time.monotonic() + 120
    while len(list(note.iterdir())) < count:
        if time.monotonic() > deadline or process.poll() is not None:
            process.kill()
            pytest.fail(f"{len(list(note.iterdir()))} of {count} workers noted: {process.communicate()}")
        time.sleep(0.05)
    return [int(path.name) for path in note.iterdir()]


def wait_for(process: subprocess.Popen, condition: Callable[[], bool]) -> None:
    """Wait until ``condition()`` holds, failing if ``process`` ends or two minutes pass first."""
    deadline = time.monotonic() + 120
    while not condition():
        assert time.monotonic() < deadline and process.poll() is None, process.communicate()
        time.sleep(0.05)


def interrupted(
    args: list[object], signum: int, ready: Callable[[subprocess.Popen], None], plugins: Path | None = None
) -> tuple[subprocess.Popen, str, str]:
    """Run ``arena ARGS`` in a process group of its own, send ``signum`` to the group (as Ctrl-C does) once
    ``ready(process)`` returns, and wait for it to end; the process and what it wrote to stdout and stderr."""
    process = subprocess.Popen(command(*args), env=environment(plugins), cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, start_new_session=True)  # fmt: skip
    try:
        ready(process)
        os.killpg(process.pid, signum)
        out, err = process.communicate(timeout=60)
    finally:
        process.kill()
    return process, out, err


def test_a_clean_run_ends_its_workers_and_leaves_the_resource_tracker_nothing(tmp_path):
    # A DQN's torchrl replay buffer holds named semaphores: a worker killed at the end leaves them registered.
    done = arena(*tournament(tmp_path / "t.db", "random,dqn", "--workers", "2"), timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "resource_tracker" not in done.stderr and "leaked" not in done.stderr, done.stderr


def test_kill_9_of_a_worker_fails_its_match_and_every_other_match_is_stored(tmp_path, hostile):
    db, note = tmp_path / "t.db", tmp_path / "workers"
    note.mkdir()
    # the sleeper sleeps at its first act: a 1-point game's first point falls about 34 steps from power-on,
    # so after an opening of up to 30 no-ops it may be played in 4 steps
    agents = f"random,tracker,hostile(mode=sleep,note={note})"
    args = tournament(db, agents, "--workers", "2", "--max-steps", "300", "--act-timeout", "0")
    process = subprocess.Popen(command(*args), env=environment(hostile), cwd=ROOT, stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)  # fmt: skip
    try:
        killed: set[int] = set()
        for count in range(1, 5):  # each match with the sleeper, as it starts; the others are played meanwhile
            for worker in set(waiting(process, note, count)) - killed:
                os.kill(worker, signal.SIGKILL)
                killed.add(worker)
        out, err = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == 1, out + err
    assert "Traceback" not in out + err and "BrokenProcessPool" not in out + err
    assert "4 match(es) failed" in out, out
    for (right, left), (error, infrastructure) in matches(db).items():
        if "hostile" in right + left:
            assert error == f"worker was killed by SIGKILL during match {right} vs {left}" and infrastructure
        else:
            assert error is None


def test_a_hung_player_loses_its_matches_within_the_limit_and_the_others_are_stored(tmp_path, hostile):
    db = tmp_path / "t.db"
    args = tournament(db, "random,tracker,hostile(mode=spin)", "--workers", "2", "--max-steps", "200")
    started = time.monotonic()
    done = arena(*args, "--act-timeout", "1", plugins=hostile, timeout=60)
    assert time.monotonic() - started < 40
    assert done.returncode == 1, done.stdout + done.stderr
    stored = matches(db)
    assert len(stored) == 6
    for (right, left), (error, infrastructure) in stored.items():
        if "hostile(mode=spin)" in (right, left):
            side = "right" if right.startswith("hostile") else "left"
            assert error is not None and not infrastructure
            assert f"{side} player hostile took more than 1 s in act() at step 0" in error
        else:
            assert error is None


def test_a_match_over_its_limit_fails_with_one_line(tmp_path, hostile):
    db = tmp_path / "t.db"
    args = tournament(db, "random,hostile(mode=sleep)", "--workers", "2", "--act-timeout", "0")
    done = arena(*args, "--match-timeout", "1", plugins=hostile, timeout=60)
    assert done.returncode == 1, done.stdout + done.stderr
    for (right, left), (error, infrastructure) in matches(db).items():
        # the supervisor stops the worker of a match stuck in act(); a match whose worker took its whole
        # limit to start (a loaded machine) stops itself at its first step, with the same cause
        stopped = f"match {right} vs {left} ran past its limit of 1.0 s; its worker was stopped"
        assert error == stopped or error.splitlines()[-1].startswith(
            "tournaments.play.players.PlayerError: the match ran past its limit of 1 s at step "
        ), error
        assert not infrastructure


def test_one_worker_is_supervised_too_and_stops_a_player_stuck_where_no_alarm_reaches_it(tmp_path, hostile):
    db = tmp_path / "t.db"
    args = tournament(db, "random,hostile(mode=native)", "--workers", "1", "--act-timeout", "1")
    # a limit the worker's start cannot take up on a loaded machine: the player is stuck before it is over
    done = arena(*args, "--match-timeout", "10", plugins=hostile, timeout=150)
    assert done.returncode == 1, done.stdout + done.stderr
    stopped = "match {} vs {} ran past its limit of 10.0 s; its worker was stopped"
    assert matches(db) == {
        (right, left): (stopped.format(right, left), False)
        for right, left in (("random", "hostile(mode=native)"), ("hostile(mode=native)", "random"))
    }


@pytest.mark.parametrize(
    ("mode", "said"),
    [
        ("seven", "returned 7 at step 0, not an action of Discrete(3)"),
        ("none", "returned None at step 0, not an action of Discrete(3)"),
        ("float", "returned 1.7 at step 0, not an action of Discrete(3)"),
        ("raise", "raised ValueError: boom in act() at step 0"),
        ("systemexit", "raised SystemExit: 0 in act() at step 0"),
        ("keyboard", "raised KeyboardInterrupt:  in act() at step 0"),
    ],
)
def test_a_player_that_breaks_the_game_is_one_line_in_play_and_a_failed_match_in_a_tournament(
    tmp_path, hostile, mode, said
):
    played = arena("play", f"hostile(mode={mode})", "vs", "random", "--points", "1", plugins=hostile)
    lines = [line for line in played.stderr.splitlines() if line.startswith("error")]
    assert played.returncode == 1, played.stdout + played.stderr
    assert "Traceback" not in played.stdout + played.stderr
    assert lines == [f"error: right player hostile {said}"], played.stderr
    debug = arena("play", f"hostile(mode={mode})", "vs", "random", "--points", "1", "--debug", plugins=hostile)
    assert debug.returncode == 1 and ("Traceback" in debug.stderr) == (mode in ("raise", "systemexit", "keyboard"))
    db = tmp_path / "t.db"
    stored = arena(*tournament(db, f"random,hostile(mode={mode})", "--workers", "1"), plugins=hostile)
    assert stored.returncode == 1, stored.stdout + stored.stderr
    errors = [error for error, _ in matches(db).values()]
    assert len(errors) == 2 and all(error is not None and said in error for error in errors)


BROKEN = "raise ImportError('no such native library')\n"


def test_a_plugin_that_fails_to_import_is_skipped_with_one_warning(tmp_path, hostile):
    plugins = plugin(tmp_path / "plugins", "broken", BROKEN, "broken = broken:Player")
    listed = arena("agents", plugins=plugins)
    assert listed.returncode == 0, listed.stderr
    warning = "warning: skipped player plugin broken (broken:Player): ImportError: no such native library"
    assert listed.stderr.splitlines() == [warning] and "tracker" in listed.stdout
    misspelt = arena("play", "trakcer", "vs", "random", plugins=plugins)
    assert misspelt.returncode == 2 and "did you mean tracker" in misspelt.stderr
    assert "Traceback" not in misspelt.stderr


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP], ids=["SIGINT", "SIGTERM", "SIGHUP"])
def test_an_interrupt_stores_what_finished_says_one_line_and_exits_with_the_signal(tmp_path, hostile, signum):
    db, note = tmp_path / "t.db", tmp_path / "workers"
    note.mkdir()
    agents = f"random,tracker,hostile(mode=sleep,note={note})"
    args = tournament(db, agents, "--workers", "2", "--max-steps", "300")
    # once both workers are asleep in a match with the sleeper
    process, out, err = interrupted(args, signum, lambda process: waiting(process, note, 2), hostile)
    assert process.returncode == 128 + signum, out + err
    for word in ("Traceback", "InvalidStateError", "leaked", "Exception in thread"):
        assert word not in out + err, out + err
    done = len([error for error, _ in matches(db).values() if error is None])
    assert f"interrupted: {len(matches(db))} of 6 matches stored in {db}, rerun to resume" in out, out
    assert done == len(matches(db))


def semaphore_holders(pid: int) -> int:
    """How many processes under ``pid`` (its children's children too) have a named semaphore mapped."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        with suppress(OSError):
            fields = stat.read_text().rpartition(")")[2].split()
            children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    held, todo = 0, list(children.get(pid, []))
    while todo:
        child = todo.pop()
        todo += children.get(child, [])
        with suppress(OSError):
            held += "/dev/shm/sem." in Path(f"/proc/{child}/maps").read_text()
    return held


@pytest.mark.skipif(not Path("/proc/self/maps").exists(), reason="finds the workers' semaphores in /proc")
def test_an_interrupt_during_dqn_matches_leaves_the_resource_tracker_nothing(tmp_path):
    # the workers are stopped mid-match, once both have the named semaphores of their DQN's replay buffer
    args = tournament(tmp_path / "t.db", "dqn,random", "--workers", "2", "--points", "21")

    def ready(process: subprocess.Popen) -> None:
        wait_for(process, lambda: semaphore_holders(process.pid) >= 2)

    process, out, err = interrupted(args, signal.SIGINT, ready)
    assert process.returncode == 130, out + err
    assert "interrupted: 0 of 2 matches stored" in out, out
    assert "resource_tracker" not in err and "leaked" not in err, err


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_an_interrupted_play_says_so_and_leaves_no_temporary_video(tmp_path, signum):
    video = tmp_path / "match.mp4"
    args = ["play", "tracker", "vs", "random", "--games", "50", "--video", video]

    def being_written() -> bool:
        return bool(list(tmp_path.glob(".match.mp4.*.partial.mp4")))

    process, out, err = interrupted(args, signum, lambda process: wait_for(process, being_written))
    assert process.returncode == 128 + signum, out + err
    assert f"interrupted ({signal.Signals(signum).name})" in err and "Traceback" not in out + err, err
    assert "resume" not in err and "stored" not in err, err  # arena play stores nothing to resume
    assert sorted(path.name for path in tmp_path.iterdir()) == []


def trained_episodes(db: Path) -> int:
    """How many training games a training run's results file holds (0 before it has any)."""
    if not db.exists():
        return 0
    with ResultStore(db, readonly=True) as store:
        runs = store.trainings()
        return sum(point.kind == "train" for point in store.curve(runs[0])) if runs else 0


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_an_interrupted_train_says_how_many_episodes_of_its_budget_are_stored(tmp_path, signum):
    out = tmp_path / "run"
    args = ["train", "ql", "--episodes", "1000", "--points", "1", "--max-steps", "300", "--out", out]

    def two_stored() -> bool:
        return trained_episodes(out / "results.sqlite") >= 2

    process, said, err = interrupted(args, signum, lambda process: wait_for(process, two_stored))
    assert process.returncode == 128 + signum, said + err
    assert "Traceback" not in said + err, said + err
    stored = trained_episodes(out / "results.sqlite")
    line = f"interrupted: {stored} of 1000 episodes stored in {out / 'results.sqlite'}, rerun to resume"
    assert line in " ".join(said.split()), said


def test_a_signal_between_an_episode_s_commit_and_its_count_says_what_the_file_holds(tmp_path, monkeypatch):
    """The signal raised where the progress is told of episode 3, which the results file holds by then (a
    SIGTERM a moment after the commit): the line says 3 episodes, read from the file."""
    from arena.cli.commands import train_outputs

    told = train_outputs.ShownProgress.add

    def add(shown: train_outputs.ShownProgress, point: CurvePoint) -> None:
        if point.episode == 3:
            raise Interrupted(signal.SIGTERM)
        told(shown, point)

    monkeypatch.setattr(train_outputs.ShownProgress, "add", add)
    out = tmp_path / "run"
    args = ["train", "ql", "--episodes", "10", "--points", "1", "--max-steps", "300", "--out", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 128 + signal.SIGTERM, result.output
    line = f"interrupted: 3 of 10 episodes stored in {out / 'results.sqlite'}, rerun to resume"
    assert line in " ".join(result.output.split()) and trained_episodes(out / "results.sqlite") == 3


def test_a_batch_file_s_time_limits_fail_the_match_of_a_hung_player(tmp_path, hostile):
    config = tmp_path / "batch.toml"
    play = '[[jobs]]\nkind = "play"\nname = "{}"\nplayers = ["hostile(mode=sleep,after=3)", "random"]\npoints = 1\n'
    config.write_text(f"act_timeout = 1\n{play.format('hung')}")
    done = arena("batch", config, "--out", tmp_path / "out", plugins=hostile, timeout=90)
    assert done.returncode == 1 and "Traceback" not in done.stderr, done.stdout + done.stderr
    assert "right player hostile took more than 1 s in act() at step 3" in done.stdout, done.stdout
    # a sleeper stopped from outside: only a pool of workers can (with one, the match runs in the batch's process)
    config.write_text(f"act_timeout = 0\nmatch_timeout = 5\nworkers = 2\n{play.format('long')}")
    done = arena("batch", config, "--out", tmp_path / "other", plugins=hostile, timeout=90)
    assert done.returncode == 1 and "ran past its limit of 5" in done.stdout, done.stdout + done.stderr
