"""Nothing lost when a write fails or is killed: one atomic-output mechanism for every file the project writes
(checkpoints and videos included), proven against SIGKILL and a full disk; a failure is one ``error:`` line on
stderr with exit code 2, and the file written before it is intact.

Some cases need a read-only folder or a full filesystem: as root (for whom permissions do not bite) they run
in a private mount namespace (``unshare -m``) with a read-only bind mount or a tiny tmpfs, and are skipped
where that is not possible.
"""

from __future__ import annotations

import errno
import json
import os
import random
import signal
import stat
import subprocess
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from agents.base import Agent
from agents.dqn.checkpoint import read_checkpoint, save_checkpoint
from agents.qlearning.table import QTable
from arena.core import files
from arena.core.files import PARTIAL, OutputError
from tests.helpers import (
    ONE_QUICK_GAME,
    arena,
    cli,
    copy_of,
    in_mount_namespace,
    partials,
    refused,
    refused_process,
    replace_stderr,
)
from tournaments.reports.video import VideoRecorder

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses


def test_an_atomic_write_replaces_the_whole_file_with_the_permissions_of_a_new_one(tmp_path: Path) -> None:
    target = tmp_path / "out.json"
    target.write_text("earlier results")
    files.write_json(target, {"x": 1})
    assert json.loads(target.read_text())["x"] == 1
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(target.stat().st_mode) == 0o666 & ~umask
    assert partials(tmp_path) == []


@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EDQUOT])
def test_a_full_disk_is_one_error_and_leaves_the_old_file_and_no_temporary(tmp_path, monkeypatch, code) -> None:
    target = tmp_path / "out.json"
    target.write_text("earlier results")

    def full(_descriptor: int) -> None:
        raise OSError(code, os.strerror(code))

    monkeypatch.setattr(files.os, "fsync", full)
    with pytest.raises(OutputError, match="disk full writing"):
        files.write_json(target, {"x": 1})
    assert target.read_text() == "earlier results" and partials(tmp_path) == []


def test_a_full_disk_at_the_end_of_a_match_is_one_line_and_the_old_json_stays(tmp_path, monkeypatch) -> None:
    target = tmp_path / "out.json"
    target.write_text("earlier results")
    monkeypatch.setattr(files.os, "fsync", lambda _fd: (_ for _ in ()).throw(OSError(errno.ENOSPC, "full")))
    result = arena("play", "tracker", "vs", "random", "--points", "1", "--json", target, "--overwrite")
    refused(result, "disk full writing", str(target))
    assert target.read_text() == "earlier results" and partials(tmp_path) == []


def test_a_full_disk_when_training_writes_its_outputs_is_one_line(tmp_path, monkeypatch) -> None:
    """``arena train`` writes its checkpoint, curve and metadata after its run: a failure there is caught by
    the CLI's outer net (every command's UserError is one line), and the run itself stays stored."""
    out = tmp_path / "run"
    fsync = os.fsync

    def full_for_outputs(fd: int) -> None:  # the disk fills once the run is stored: its outputs cannot be written
        if any(name in os.readlink(f"/proc/self/fd/{fd}") for name in ("agent.", "curve.", "best.")):
            raise OSError(errno.ENOSPC, "full")
        fsync(fd)

    monkeypatch.setattr(files.os, "fsync", full_for_outputs)
    refused(arena("train", "ql", "--episodes", "1", "--points", "1", "--out", out), "disk full writing")
    assert (out / "results.sqlite").is_file() and partials(out) == []
    monkeypatch.undo()
    again = arena("train", "ql", "--episodes", "1", "--points", "1", "--out", out)  # resumes: nothing to learn
    assert again.exit_code == 0, again.output
    assert (out / "agent.ckpt").is_file()


def refused_for_a_full_disk(completed: subprocess.CompletedProcess) -> list[str]:
    """What a full-disk script printed after its command's ``rc=`` line, once that command is checked to have
    failed with one "disk full writing" line and exit code 2."""
    status = completed.stderr.splitlines()
    rc_line = next(index for index, line in enumerate(status) if line.startswith("rc="))
    assert status[rc_line] == "rc=2", completed.stderr
    refused_process(replace_stderr(completed, "\n".join(status[:rc_line]) + "\n"), "disk full writing")
    return status[rc_line + 1 :]


def test_a_really_full_filesystem_is_one_line_and_loses_nothing(tmp_path: Path) -> None:
    """A 256 KiB tmpfs filled to the last byte: the JSON of a match cannot be written, and the earlier one
    is still there, whole, with no temporary file beside it."""
    folder = tmp_path / "full"
    folder.mkdir()
    script = f"""
mount -t tmpfs -o size=256k tmpfs {folder}
echo earlier results > {folder}/out.json
head -c 1000000 /dev/zero > {folder}/filler 2>/dev/null
{cli("play", "tracker", "vs", "random", "--points", "1", "--json", folder / "out.json", "--overwrite")}
echo "rc=$?" >&2
cat {folder}/out.json >&2
ls -a {folder} >&2
"""
    completed = in_mount_namespace(script)
    after = refused_for_a_full_disk(completed)
    assert after[0] == "earlier results"
    assert not any(PARTIAL in line for line in after[1:]), completed.stderr


def test_a_results_file_on_a_full_filesystem_is_one_line_and_leaves_no_empty_file(tmp_path: Path) -> None:
    folder = tmp_path / "full"
    folder.mkdir()
    script = f"""
mount -t tmpfs -o size=256k tmpfs {folder}
head -c 1000000 /dev/zero > {folder}/filler 2>/dev/null
{cli("tournament", "--agents", "tracker,random", *ONE_QUICK_GAME, "--db", folder / "t.db")}
echo "rc=$?" >&2
ls -a {folder} >&2
"""
    completed = in_mount_namespace(script)
    assert sorted(refused_for_a_full_disk(completed)) == [".", "..", "filler"], completed.stderr


def test_only_a_regular_file_is_ever_replaced(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    link = tmp_path / "link-to-fifo"
    link.symlink_to(fifo)
    for target, message in ((fifo, "not a regular file"), (link, "not a regular file"), (tmp_path, "directory")):
        with pytest.raises(OutputError, match=message):
            files.write_bytes(target, b"new")
    assert stat.S_ISFIFO(fifo.stat().st_mode) and partials(tmp_path) == []
    if Path("/dev/full").exists():  # checked only: nothing here can write to it
        with pytest.raises(OutputError, match="not a regular file"):
            files.check_replaceable("/dev/full")
    real, alias = tmp_path / "real.json", tmp_path / "alias.json"
    real.write_text("old")
    alias.symlink_to(real)
    files.write_text(alias, "new")  # a link is followed: its file is replaced, the link kept
    assert alias.is_symlink() and real.read_text() == "new"


def test_a_device_or_fifo_given_with_overwrite_is_refused_before_anything_runs(tmp_path: Path) -> None:
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    refused(arena("play", "tracker", "vs", "random", "--json", fifo, "--overwrite"), "not a regular file")
    refused(arena("results", tmp_path / "absent.db", "--csv", fifo, "--overwrite"), "not a regular file")
    if Path("/dev/full").exists():  # refused by the check that runs first; `results` of no file writes nothing
        refused(arena("results", tmp_path / "absent.db", "--json", "/dev/full", "--overwrite"), "not a regular file")
        assert stat.S_ISCHR(os.stat("/dev/full").st_mode)
    assert stat.S_ISFIFO(fifo.stat().st_mode)


def test_two_outputs_of_one_command_cannot_be_one_file(tmp_path: Path, results_db: Path) -> None:
    out = tmp_path / "out"
    refused(arena("play", "tracker", "vs", "random", "--json", out, "--video", out), "--json and --video")
    db = copy_of(results_db, tmp_path)
    before = db.read_bytes()
    tournament = ["tournament", "--agents", "tracker,random", "--db", db]
    refused(arena(*tournament, "--json", db, "--overwrite"), "--db and --json")
    refused(arena("results", db, "--csv", db, "--overwrite"), "the results file and --csv")
    refused(arena("results", db, "--json", "-", "--csv", "-"), "--json and --csv")
    refused(arena("pendulum", "--plots", tmp_path, "--json", tmp_path / "theta.png"), "--json and --plots' theta.png")
    assert db.read_bytes() == before and not out.exists()


class _BigState(Agent):
    """A player whose JSON checkpoint is large enough for a kill to land in the middle of writing it."""

    name = "big"

    def __init__(self, version: int = 0) -> None:
        super().__init__()
        self.values = [version] * 300_000

    def act(self, observation: object) -> int:
        return 0

    def state_dict(self) -> dict[str, object]:
        return {"values": self.values}

    def load_state_dict(self, state: dict[str, object]) -> None:
        self.values = list(state["values"])  # type: ignore[arg-type]


def _read_agent(path: Path) -> int:
    agent = _BigState()
    agent.load(path)
    assert len(set(agent.values)) == 1 and len(agent.values) == 300_000
    return agent.values[0]


def _qtable(version: int) -> QTable:
    table = QTable(3)
    for state in range(40_000):
        table.update((state, version), 0, 1.0 + version, None)
    return table


def _read_qtable(path: Path) -> int:
    table, _, _ = QTable.load(path, agent="ql")
    versions = {state[1] for state in table.states()}
    assert len(table) == 40_000 and len(versions) == 1
    return versions.pop()


def _read_dqn(path: Path) -> int:
    payload = read_checkpoint(path)
    weights = payload["q_network"]["w"]
    assert weights.shape == (1_000_000,) and bool((weights == payload["steps"]).all())
    return payload["steps"]


CHECKPOINTS = {  # what is saved (built before any fork: a forked child only writes), how, and how it is read
    "agent-json": (lambda version: _BigState(version), lambda agent, path: agent.save(path), _read_agent),
    "q-table": (_qtable, lambda table, path: table.save(path, agent="ql"), _read_qtable),
    "dqn": (
        lambda version: (torch.full((1_000_000,), float(version)), version),
        lambda saved, path: save_checkpoint(path, {"mode": "features"}, {"w": saved[0]}, saved[1], 0),
        _read_dqn,
    ),
}


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
@pytest.mark.parametrize("kind", list(CHECKPOINTS))
def test_a_checkpoint_killed_mid_save_is_absent_the_old_one_or_the_new_one(tmp_path: Path, kind: str) -> None:
    """A writer saves version 0, 1, 0, 1... over one path; SIGKILLed at random moments and while it writes, it
    always leaves the path absent or holding one whole version, never a truncated file."""
    make, save, read = CHECKPOINTS[kind]
    versions = [make(0), make(1)]
    target = tmp_path / "checkpoint"
    rng = random.Random(0)
    started = time.perf_counter()
    save(versions[0], target)
    window = max(0.3, 2 * (time.perf_counter() - started))  # two saves at this machine's present speed
    target.unlink()
    seen, mid_write, kills = set(), 0, 0
    while (seen != {0, 1} or not mid_write) and kills < 80:  # until both versions and a kill mid-write
        kills += 1
        child = os.fork()
        if child == 0:  # the writer: saves until it is killed, starting with version 0 or 1 in turn
            try:
                while True:
                    for version in versions[kills % 2 :] + versions[: kills % 2]:
                        save(version, target)
            finally:
                os._exit(1)
        if kills % 3:  # at a random moment
            time.sleep(rng.uniform(0.02, window))
        else:  # as soon as a new version's temporary file is seen: a kill mid-write on a machine of any speed
            deadline = time.perf_counter() + 4 * window
            while not partials(tmp_path) and time.perf_counter() < deadline:
                time.sleep(0.0005)
        os.kill(child, signal.SIGKILL)
        os.waitpid(child, 0)
        if target.exists():
            seen.add(read(target))
        left = partials(tmp_path)
        mid_write += bool(left)
        for path in left:  # what only SIGKILL leaves behind; a later run of the project clears it
            path.unlink()
    assert seen == {0, 1}, seen
    assert mid_write > 0  # some kills landed while a new version was being written


def test_a_video_is_in_place_only_when_recorded_whole(tmp_path: Path) -> None:
    target = tmp_path / "match.mp4"
    target.write_bytes(b"earlier video")
    frame = np.zeros((210, 160, 3), np.uint8)
    with pytest.raises(KeyboardInterrupt), VideoRecorder(target) as recorder:
        recorder(frame)
        raise KeyboardInterrupt
    assert target.read_bytes() == b"earlier video" and partials(tmp_path) == []
    with VideoRecorder(target) as recorder:
        for _ in range(5):
            recorder(frame)
    capture = cv2.VideoCapture(str(target))
    assert capture.isOpened() and capture.get(cv2.CAP_PROP_FRAME_COUNT) == 5
    capture.release()
    assert partials(tmp_path) == []
