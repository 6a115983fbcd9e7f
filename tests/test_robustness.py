"""Nothing lost, no traceback: every bad input is one ``error:`` line on stderr with exit code 2, and the files
written before it are intact (issue 16).

Classes of problem, each with its tests below: outputs written atomically (one mechanism for every file,
checkpoints included, proven against SIGKILL and a full disk); batch output folders claimed by a marker;
files validated when they are opened (Q-tables, DQN checkpoints, JSON checkpoints, results files); specs
canonicalised before they are compared, stored or shown (and never read as Rich markup); statistics that
do not depend on the order in which matches finished; and the CLI's conventions (``--version``, ``--json -``,
80 columns, new folders, negative seeds, bad parameters in every world).

Some cases need a read-only folder or a full filesystem: as root (for whom permissions do not bite) they run
in a private mount namespace (``unshare -m``) with a read-only bind mount or a tiny tmpfs, and are skipped
where that is not possible.
"""

from __future__ import annotations

import csv
import errno
import io
import json
import os
import random
import shutil
import signal
import sqlite3
import stat
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from typer.testing import CliRunner

from agents import registry
from agents.base import Agent, CheckpointError
from agents.dqn.checkpoint import read_checkpoint, save_checkpoint
from agents.qlearning.table import QTable
from agents.spec import parse_spec
from arena import __version__
from arena.cli.app import app
from arena.core import files
from arena.core.files import PARTIAL, OutputError
from tournaments.competitions.roundrobin import load_report
from tournaments.reports.tables import report_to_dict
from tournaments.reports.video import VideoRecorder
from tournaments.results.standings import tally
from tournaments.results.store import ResultStore

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()
PAIR = ["--games", "1", "--points", "1", "--workers", "1"]
EMULATOR_BANNER = ("A.L.E: Arcade Learning Environment", "[Powered by Stella]")  # printed by ALE's C++ on fd 2


def arena(*args: object, **kwargs: object):
    return runner.invoke(app, [str(arg) for arg in args], **kwargs)


def refused(result, *words: str) -> None:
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


def partials(folder: Path) -> list[Path]:
    """The temporary files of atomic writes under ``folder``."""
    return sorted(path for path in folder.rglob(f"*{PARTIAL}*"))


def in_mount_namespace(script: str, timeout: int = 300) -> subprocess.CompletedProcess:
    """Run a shell script as root in a private mount namespace, where it may mount a read-only folder or a
    tiny filesystem that nobody else sees; skips the test where that is not possible."""
    if os.name != "posix" or os.geteuid() != 0 or shutil.which("unshare") is None:
        pytest.skip("needs root and unshare for a private mount namespace")
    if subprocess.run(["unshare", "-m", "true"], capture_output=True, check=False).returncode != 0:
        pytest.skip("cannot create a mount namespace here")
    environment = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        ["unshare", "-m", "sh", "-c", script], capture_output=True, text=True, timeout=timeout, env=environment,
        check=False, cwd=ROOT,
    )  # fmt: skip


def cli(*args: object) -> str:
    """The command line of ``arena ARGS`` in another process, for a shell script."""
    import shlex

    return " ".join(shlex.quote(str(part)) for part in (sys.executable, "-m", "arena.cli.app", *args))


@pytest.fixture(scope="module")
def results_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished tournament of three players (a pair with cpu too)."""
    db = tmp_path_factory.mktemp("robust") / "t.db"
    result = arena("tournament", "--agents", "tracker,random,cpu", *PAIR, "--db", db)
    assert result.exit_code == 0, result.output
    return db


def copy_of(db: Path, folder: Path) -> Path:
    copy = folder / db.name
    shutil.copy(db, copy)
    return copy


# -- 1. one atomic-output mechanism -----------------------------------------------------------------------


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
    status = completed.stderr.splitlines()
    rc_line = next(index for index, line in enumerate(status) if line.startswith("rc="))
    assert status[rc_line] == "rc=2", completed.stderr
    refused_process(replace_stderr(completed, "\n".join(status[:rc_line]) + "\n"), "disk full writing")
    assert status[rc_line + 1] == "earlier results"
    assert not any(PARTIAL in line for line in status[rc_line + 2 :]), completed.stderr


def test_a_results_file_on_a_full_filesystem_is_one_line_and_leaves_no_empty_file(tmp_path: Path) -> None:
    folder = tmp_path / "full"
    folder.mkdir()
    script = f"""
mount -t tmpfs -o size=256k tmpfs {folder}
head -c 1000000 /dev/zero > {folder}/filler 2>/dev/null
{cli("tournament", "--agents", "tracker,random", *PAIR, "--db", folder / "t.db")}
echo "rc=$?" >&2
ls -a {folder} >&2
"""
    completed = in_mount_namespace(script)
    status = completed.stderr.splitlines()
    rc_line = next(index for index, line in enumerate(status) if line.startswith("rc="))
    assert status[rc_line] == "rc=2", completed.stderr
    refused_process(replace_stderr(completed, "\n".join(status[:rc_line]) + "\n"), "disk full writing")
    assert sorted(status[rc_line + 1 :]) == [".", "..", "filler"], completed.stderr


def replace_stderr(completed: subprocess.CompletedProcess, stderr: str) -> subprocess.CompletedProcess:
    return subprocess.CompletedProcess(completed.args, 2, completed.stdout, stderr)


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
    payload = read_checkpoint(path, torch.device("cpu"))
    weights = payload["q_network"]["w"]
    assert weights.shape == (1_000_000,) and bool((weights == payload["steps"]).all())
    return payload["steps"]


CHECKPOINTS = {  # what is saved (built before any fork: a forked child only writes), how, and how it is read
    "agent-json": (lambda version: _BigState(version), lambda agent, path: agent.save(path), _read_agent),
    "q-table": (_qtable, lambda table, path: table.save(path, agent="ql"), _read_qtable),
    "dqn": (
        lambda version: (torch.full((1_000_000,), float(version)), version),
        lambda saved, path: save_checkpoint(path, {"mode": "features"}, {"w": saved[0]}, saved[1]),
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


# -- 2. batch output folders claimed by a marker ----------------------------------------------------------

BATCH = """\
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


@pytest.fixture(scope="module")
def batch_config(tmp_path_factory: pytest.TempPathFactory) -> Path:
    config = tmp_path_factory.mktemp("batch") / "batch.toml"
    config.write_text(BATCH)
    return config


def test_a_batch_refuses_a_folder_it_did_not_make_unless_it_is_empty(tmp_path: Path, batch_config: Path) -> None:
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "report.html").write_text("my own report")
    (mine / "pair.json").write_text("my own data")
    refused(arena("batch", batch_config, "--out", mine), str(mine), "not empty")
    assert sorted(p.name for p in mine.iterdir()) == ["pair.json", "report.html"]
    assert (mine / "report.html").read_text() == "my own report"
    empty = tmp_path / "empty"
    empty.mkdir()
    result = arena("batch", batch_config, "--out", empty)
    assert result.exit_code == 0, result.output
    assert (empty / ".arena-run").is_file() and (empty / "report.html").is_file()
    again = arena("batch", batch_config, "--out", empty)  # the marker claims it: a rerun resumes
    assert again.exit_code == 0 and "already" in again.stdout
    (empty / ".arena-run").rename(empty / ".arena-batch")  # as a folder of the version before has it
    older = arena("batch", batch_config, "--out", empty)
    assert older.exit_code == 0 and (empty / ".arena-run").is_file()
    (empty / ".arena-run").unlink()  # as a folder of an older version has it: config copy and results
    (empty / ".arena-batch").unlink()
    oldest = arena("batch", batch_config, "--out", empty)
    assert oldest.exit_code == 0 and (empty / ".arena-run").is_file()


def test_a_killed_batch_leaves_only_whole_files_and_its_rerun_clears_what_it_left(
    tmp_path: Path, batch_config: Path
) -> None:
    out = tmp_path / "out"
    command = [sys.executable, "-m", "arena.cli.app", "batch", str(batch_config), "--out", str(out)]
    for delay in (4.0, 7.0):
        process = subprocess.Popen(
            command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
        )
        time.sleep(delay)
        os.killpg(process.pid, signal.SIGKILL)  # the batch and its workers, as a killed container would be
        process.wait()
        for path in out.rglob("*"):
            if path.is_file() and PARTIAL not in path.name and not path.name.startswith("results.sqlite"):
                assert path.stat().st_size > 0, path
                if path.suffix == ".png":
                    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path
                if path.suffix == ".json":
                    json.loads(path.read_text())
    (out / "plots" / f".pair-ratings.png.x{PARTIAL}.png").write_bytes(b"")  # as a kill mid-write leaves one
    finished = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600, check=False)
    assert finished.returncode == 0, finished.stderr
    assert partials(out) == []
    for png in (out / "plots").glob("*.png"):
        assert png.stat().st_size > 0 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# -- 3. files validated when they are opened --------------------------------------------------------------


def _qtable_file(path: Path, header: dict[str, object], states: np.ndarray, values: np.ndarray) -> Path:
    base = {"format": "mprl-arena-qtable", "version": 1, "n_actions": 3, "state_dim": 5, "alpha": 0.7,
            "gamma": 0.7, "agent": "ql"}  # fmt: skip
    with path.open("wb") as file:
        np.savez_compressed(file, header=json.dumps(base | header), states=states, values=values,
                            flagged=np.zeros(0, np.int64))  # fmt: skip
    return path


@pytest.fixture
def good_qtable(tmp_path: Path) -> Path:
    path = tmp_path / "good.npz"
    table = QTable(3)
    for state in range(2000):
        table.update((state, 1, 2, 3, 4), 1, 1.0, None)
    table.save(path, agent="ql")
    return path


def test_a_truncated_or_byte_flipped_qtable_is_one_line(tmp_path: Path, good_qtable: Path) -> None:
    data = good_qtable.read_bytes()
    damaged = {
        "truncated": data[: len(data) // 2],
        "flipped": data[:200] + bytes(b ^ 0xFF for b in data[200:400]) + data[400:],
        "flipped-deep": data[: len(data) // 2] + bytes(b ^ 0x55 for b in data[len(data) // 2 : -100]) + data[-100:],
        "empty": b"",
    }
    for name, content in damaged.items():
        path = tmp_path / f"{name}.npz"
        path.write_bytes(content)
        refused(arena("play", f"ql@{path}", "vs", "cpu", "--points", "1"), str(path))


@pytest.mark.parametrize(
    "header, states, values, message",
    [
        ({"n_actions": "3"}, np.zeros((1, 5), np.int64), np.zeros((1, 3)), "n_actions"),
        ({"alpha": float("nan")}, np.zeros((1, 5), np.int64), np.zeros((1, 3)), "alpha=nan"),
        ({"gamma": [0.7]}, np.zeros((1, 5), np.int64), np.zeros((1, 3)), "gamma"),
        ({"state_dim": 5}, np.zeros((1, 3), np.int64), np.zeros((1, 3)), "3 dimensions"),
        ({"state_dim": 3}, np.zeros((1, 3), np.int64), np.zeros((1, 3)), "3-dimensional states"),
        ({}, np.zeros((1, 5), np.int64), np.full((1, 3), np.nan), "NaN"),
        ({}, np.zeros((1, 5)), np.zeros((1, 3)), "states"),
        ({}, np.zeros((2, 5), np.int64), np.zeros((2, 3)), "twice"),
        ({}, np.zeros((2, 5), np.int64), np.zeros((1, 3)), "values of shape"),
    ],
)
def test_a_forged_qtable_is_one_line(tmp_path: Path, header, states, values, message) -> None:
    path = _qtable_file(tmp_path / "forged.npz", header, states, values)
    with pytest.raises(CheckpointError, match=message):
        registry.create(f"ql@{path}")
    refused(arena("play", f"ql@{path}", "vs", "cpu", "--points", "1"), message)


@pytest.mark.parametrize(
    "change, message",
    [
        ({"q_network": [1, 2, 3]}, "q_network is a list"),
        ({"q_network": {"w": [1.0]}}, "not a tensor"),
        ({"q_network": {"w": torch.tensor([float("nan")])}}, "NaN"),
        ({"steps": "many"}, "steps='many'"),
        ({"config": ["features"]}, "config is not a dict"),
    ],
)
def test_a_forged_dqn_checkpoint_is_one_line(tmp_path: Path, change: dict[str, object], message: str) -> None:
    path = tmp_path / "forged.pt"
    payload = {"format": "mprl-arena-dqn", "version": 1, "arena_version": __version__, "steps": 0,
               "config": {"mode": "features", "hidden": 128, "history": 2, "world": "pong"},
               "q_network": {"w": torch.zeros(2)}}  # fmt: skip
    torch.save(payload | change, path)
    refused(arena("play", f"dqn@{path}", "vs", "cpu", "--points", "1"), message)


@pytest.mark.parametrize(
    "content, message",
    [
        ("[]", "not an MPRL Arena agent checkpoint"),
        ('{"format": "mprl-arena-agent", "version": 1, "agent": "tracker", "state": [1]}', "state is a list"),
        ('{"format": "mprl-arena-agent", "version": 2, "agent": "tracker", "state": {}}', "version 2"),
        ('{"format": "mprl-arena-agent", "version": 1, "agent": "random", "state": {}}', "holds a 'random'"),
        ("[" * 100_000, "cannot read checkpoint"),
        ("\xff\xfe", "cannot read checkpoint"),
    ],
)
def test_a_json_checkpoint_of_the_wrong_shape_is_one_line(tmp_path: Path, content: str, message: str) -> None:
    path = tmp_path / "tracker.json"
    path.write_bytes(content.encode("latin-1"))
    refused(arena("play", f"tracker@{path}", "vs", "cpu", "--points", "1"), message)


def test_an_empty_qtable_saves_and_loads(tmp_path: Path) -> None:
    registry.create("ql@fresh").save(tmp_path / "empty.npz")
    assert len(QTable.load(tmp_path / "empty.npz")[0]) == 0


def _flip_page(db: Path, page: int) -> None:
    size = sqlite3.connect(db).execute("PRAGMA page_size").fetchone()[0]
    with db.open("r+b") as file:
        file.seek(size * (page - 1))
        file.write(b"\x5a" * size)


@pytest.mark.parametrize("page", [2, 3, 4])
def test_a_results_file_with_a_damaged_page_is_one_line_and_left_as_it_is(tmp_path, results_db, page) -> None:
    db = copy_of(results_db, tmp_path)
    _flip_page(db, page)
    before = db.read_bytes()
    refused(arena("results", db), str(db), "corrupt")
    refused(arena("tournament", "--agents", "tracker,random,cpu", *PAIR, "--db", db), str(db), "corrupt")
    assert db.read_bytes() == before


def test_a_match_of_an_unknown_player_or_a_damaged_config_is_one_line(tmp_path: Path, results_db: Path) -> None:
    db = copy_of(results_db, tmp_path)
    with sqlite3.connect(db) as connection:
        connection.execute("UPDATE match SET right_spec = 'ghost' WHERE id = 1")
    refused(arena("results", db), "ghost is not one of its players")
    with sqlite3.connect(db) as connection:
        connection.execute("UPDATE tournament SET config = '{\"players\": ' WHERE id = 1")
    refused(arena("results", db), "corrupt", "not JSON")
    with sqlite3.connect(db) as connection:
        connection.execute("UPDATE tournament SET config = '{\"colour\": 1}' WHERE id = 1")
    refused(arena("results", db), "corrupt", "does not fit")


def test_a_results_file_where_no_file_can_be_is_one_line() -> None:
    if not Path("/proc/self").is_dir():
        pytest.skip("needs /proc")
    refused(arena("tournament", "--agents", "tracker,random", "--db", "/proc/x.db"), "/proc/x.db")


def _read_only_folder_script(folder: Path, command: str) -> str:
    return f"mount --bind -o ro {folder} {folder}\n{command}\necho rc=$? >&2\n"


def test_a_wal_results_file_in_a_read_only_folder_is_read(tmp_path: Path, results_db: Path) -> None:
    """A results file is in WAL mode: reading it needs a ``-shm`` file beside it, which a read-only folder
    cannot take. It is read anyway (as an immutable file), and with changes not merged in, refused clearly."""
    folder = tmp_path / "ro"
    folder.mkdir()
    db = copy_of(results_db, folder)
    completed = in_mount_namespace(_read_only_folder_script(folder, cli("results", db)))
    assert completed.stderr.strip().endswith("rc=0"), completed.stderr
    assert "tournament 1:" in completed.stdout
    (folder / "t.db-wal").write_bytes(b"\0" * 100)  # as a killed writer leaves it
    completed = in_mount_namespace(_read_only_folder_script(folder, cli("results", db)))
    lines = completed.stderr.splitlines()
    assert lines[-1] == "rc=2", completed.stderr
    refused_process(replace_stderr(completed, "\n".join(lines[:-1]) + "\n"), "read-only", "t.db-wal")


# -- 4. specs canonicalised, never markup -------------------------------------------------------------------


def test_two_spellings_of_one_player_are_one_player() -> None:
    for spellings in (("tracker(deadzone=2)", "tracker( deadzone=2.0 )", "tracker"),
                      ("mprl(h_y=6)", "mprl(h_y=6.0)", "mprl( h_y = 6 , alpha=0.7)"),
                      ("dqn@fresh", "dqn(pretrained=false)"), ("ql@fresh", "ql(pretrained=false)"),
                      ("ql", "ql(epsilon=0)", "ql(pretrained=true)")):  # fmt: skip
        assert len({registry.canonical(spec) for spec in spellings}) == 1, spellings
    assert registry.canonical("dqn(lr=1e-5)") == "dqn(lr=1e-05)"
    assert registry.canonical("mprl(alpha=0.50)", "pendulum") == "mprl(alpha=0.5)"
    result = arena("tournament", "--agents", "tracker(deadzone=2),tracker( deadzone=2.0 ),random", *PAIR)
    refused(result, "given more than once", "tracker(deadzone=2)", "tracker( deadzone=2.0 )")
    refused(arena("pendulum", "--agents", "ql,ql(alpha=0.7)"), "distinct")


def test_the_documented_spellings_are_canonical_as_they_are() -> None:
    """Specs stored by earlier versions in their usual spelling keep it: results files and configs' digests
    stay as they were."""
    for spec in ("tracker", "mprl(h_y=6,r_agree=0.3,r_disagree=-0.1)", "dqn@runs/dqn/model.pt",
                 "ql(alpha=0.5)@runs/ql/qtable.npz", "tracker(deadzone=3)", "random(actions=2)"):  # fmt: skip
        assert registry.canonical(spec) == str(parse_spec(spec)) == spec


def test_a_checkpoint_for_the_atari_cpu_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "cpu.json"
    path.write_text("{}")
    refused(arena("play", "tracker", "vs", f"cpu@{path}"), "cpu takes no checkpoint")
    refused(arena("play", f"cpu@{path}", "vs", "tracker"), "cpu takes no checkpoint")
    refused(arena("tournament", "--agents", f"tracker,cpu@{path}", *PAIR), "cpu takes no checkpoint")


def test_a_tournament_stored_in_the_older_spelling_resumes_with_it(tmp_path: Path) -> None:
    """A results file written before specs were canonical holds ``tracker(deadzone=3.0)``: the same command
    resumes that tournament (every match is there) instead of starting another, and shows the stored name."""
    db = tmp_path / "t.db"
    assert arena("tournament", "--agents", "tracker(deadzone=3),random", *PAIR, "--db", db).exit_code == 0
    with ResultStore(db, readonly=True) as store:
        stored = store.tournament()
    older = replace(stored.config, players=("tracker(deadzone=3.0)", "random"))
    with sqlite3.connect(db) as connection:  # what the earlier version wrote: its own spelling everywhere
        connection.execute(
            "UPDATE tournament SET config = ?, config_hash = ?",
            (json.dumps(older.to_dict(), sort_keys=True), older.digest()),
        )
        for column in ("right_spec", "left_spec"):
            connection.execute(
                f"UPDATE match SET {column} = 'tracker(deadzone=3.0)' WHERE {column} = 'tracker(deadzone=3)'"
            )
    again = arena("tournament", "--agents", "random,tracker(deadzone=3.0)", *PAIR, "--db", db)
    assert again.exit_code == 0, again.output
    assert "2 of 2 matches already played" in again.stdout and "tracker(deadzone=3.0)" in again.stdout
    with ResultStore(db, readonly=True) as store:
        assert len(store.tournaments()) == 1


def test_a_league_stored_in_the_older_spelling_resumes_with_it(tmp_path: Path) -> None:
    from tournaments.competitions.league import league_config, run_league
    from tournaments.results.configs import LeagueConfig

    db = tmp_path / "l.db"
    with ResultStore(db) as store:  # as an earlier version stored it: the spec as typed
        run_league(LeagueConfig(("mpc( horizon=20 )",), 1, 1, 0, 50), store)
    again = arena("pendulum", "--agents", "mpc", "--episodes", "1", "--seeds", "1", "--max-steps", "50", "--db", db)
    assert again.exit_code == 0, again.output
    assert "league 1 stored" in again.stdout
    with ResultStore(db, readonly=True) as store:
        assert [league.config.agents for league in store.leagues()] == [("mpc( horizon=20 )",)]
    assert league_config(["mpc( horizon=20 )"], 1, 1, 0, 50).agents == ("mpc",)


def test_specs_are_never_read_as_rich_markup(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A checkpoint path with ``[/]`` (a closing tag) must not crash a tournament, and ``[red]`` must be shown
    as typed, in the tables, the live lines, the report and the error messages."""
    for folder in ("[", "[red]"):
        (tmp_path / folder).mkdir()
    registry.create("tracker").save(tmp_path / "[" / "]x.json")
    registry.create("tracker").save(tmp_path / "[red]" / "t.json")
    closing, red = f"tracker@{tmp_path}/[/]x.json", f"tracker@{tmp_path}/[red]/t.json"
    result = arena("tournament", "--agents", f"{closing},{red}", *PAIR, "--db", tmp_path / "t.db",
                   "--json", tmp_path / "t.json", "--stats")  # fmt: skip
    assert result.exit_code == 0, result.output
    lines = result.stdout.splitlines()  # one line per finished match, the specs as typed
    assert any(f"{red} (right) vs {closing} (left)" in line for line in lines), result.stdout
    report = json.loads((tmp_path / "t.json").read_text())
    assert {row["player"] for row in report["standings"]} == {closing, red}
    shown = arena("play", red, "vs", "random", "--points", "1", "--json", tmp_path / "p.json")
    assert shown.exit_code == 0, shown.output
    assert json.loads((tmp_path / "p.json").read_text())["match"]["right"] == red
    monkeypatch.chdir(tmp_path)
    shown = arena("play", "tracker@[red]/t.json", "vs", "random", "--points", "1")
    assert shown.exit_code == 0 and "tracker@[red]/t.json (right) vs random (left)" in shown.stdout
    refused(arena("play", "tracker@[red]/absent.json", "vs", "random"), "[red]/absent.json")
    refused(arena("play", "[/]", "vs", "random"), "'[/]'")


# -- 5. statistics independent of the order matches finished in ----------------------------------------------


def test_the_report_does_not_depend_on_the_order_matches_finished_in(results_db: Path) -> None:
    with ResultStore(results_db, readonly=True) as store:
        tournament = store.tournament()
        matches = store.matches(tournament.id)
    orders = (matches, matches[::-1], matches[1:] + matches[:1])
    reports = [report_to_dict(tally(tournament, order, len(matches))) for order in orders]
    for report in reports[1:]:
        assert report["standings"] == reports[0]["standings"]
        assert report["head_to_head"] == reports[0]["head_to_head"]


def test_one_worker_and_two_give_the_same_standings_and_intervals(tmp_path: Path) -> None:
    standings = []
    for workers in (1, 2):
        out = tmp_path / f"w{workers}.json"
        result = arena("tournament", "--agents", "tracker,random,tracker(deadzone=9)", "--games", "1", "--points", "1",
                       "--workers", workers, "--db", tmp_path / f"w{workers}.db", "--json", out)  # fmt: skip
        assert result.exit_code == 0, result.output
        standings.append(json.loads(out.read_text())["standings"])
    assert standings[0] == standings[1]


def test_a_negative_seed_gives_a_readable_results_file(tmp_path: Path) -> None:
    db = tmp_path / "t.db"
    result = arena("tournament", "--agents", "tracker,random,cpu", "--games", "1", "--points", "1", "--seed", "-7",
                   "--workers", "1", "--db", db)  # fmt: skip
    assert result.exit_code == 0, result.output
    shown = arena("results", db, "--json", tmp_path / "r.json")
    assert shown.exit_code == 0, shown.output
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["tournament"]["config"]["seed"] == -7
    assert any(row["rating_low"] is not None for row in report["standings"])
    assert load_report(db).tournament.config.seed == -7


# -- 6. CLI conventions ------------------------------------------------------------------------------------


def test_version() -> None:
    result = arena("--version")
    assert result.exit_code == 0 and result.stdout.strip() == f"arena {__version__}"


def test_json_to_stdout_keeps_status_lines_out_of_it(tmp_path: Path, results_db: Path) -> None:
    played = arena("play", "tracker", "vs", "random", "--points", "1", "--json", "-")
    assert played.exit_code == 0, played.output
    assert json.loads(played.stdout)["match"]["right"] == "tracker"
    assert "tracker (right) vs random (left)" in played.stderr  # the table went to stderr
    shown = arena("results", results_db, "--json", "-")
    assert shown.exit_code == 0 and len(json.loads(shown.stdout)["standings"]) == 3
    rows = arena("results", results_db, "--csv", "-")
    assert rows.exit_code == 0 and len(list(csv.DictReader(io.StringIO(rows.stdout)))) == 3
    assert "tournament 1:" in arena("results", results_db).stdout  # without `-` the tables stay on stdout
    refused(arena("play", "tracker", "vs", "random", "--video", "-"), "standard output")


def test_tables_fit_80_columns_and_the_statistics_wait_to_be_asked_for(tmp_path: Path) -> None:
    db = tmp_path / "t.db"
    players = ("ql(alpha=0.5)", "tracker(deadzone=3.5)", "random")
    result = arena("tournament", "--agents", ",".join(players), *PAIR, "--db", db)
    assert result.exit_code == 0, result.output
    shown = arena("results", db, env={"COLUMNS": "80"})
    assert shown.exit_code == 0
    lines = shown.stdout.splitlines()
    assert max(len(line) for line in lines) <= 80
    standings = lines[: next(i for i, line in enumerate(lines) if "Bradley–Terry" in line)]
    for player in players[::2]:  # whole on its line, not folded into a column squeezed by the statistics
        assert any(player in line for line in standings), shown.stdout
    assert "q_states" not in shown.stdout
    with_stats = arena("results", db, "--stats")
    assert "mean statistics per game" in with_stats.stdout and "q_states" in with_stats.stdout


def test_new_output_folders_are_made_and_a_file_in_the_way_is_one_line(tmp_path: Path) -> None:
    plots = tmp_path / "new" / "plots"
    result = arena("pendulum", "--agents", "mpc", "--episodes", "1", "--seeds", "1", "--max-steps", "20",
                   "--plots", plots)  # fmt: skip
    assert result.exit_code == 0, result.output
    assert sorted(p.name for p in plots.iterdir()) == ["theta.png", "violations.png"]
    blocker = tmp_path / "file"
    blocker.write_text("mine")
    refused(arena("pendulum", "--agents", "mpc", "--plots", blocker / "plots"), "cannot create --plots")
    refused(arena("train", "ql", "--episodes", "1", "--out", blocker / "run"), "cannot create")
    refused(arena("experiment", "fig3", "--episodes", "1", "--seeds", "1", "--out", blocker / "exp"), "cannot create")
    assert blocker.read_text() == "mine"


# -- 7. bad values in every world, and more ------------------------------------------------------------------


@pytest.mark.parametrize(
    "args, words",
    [
        (["play", "tracker(deadzone=nan)", "vs", "cpu"], ["deadzone=nan", "finite"]),
        (["play", "mprl(alpha=inf)", "vs", "cpu"], ["alpha=inf", "finite"]),
        (["play", "ql(alpha=-1)", "vs", "cpu"], ["alpha=-1.0", "out of range"]),
        (["play", "tracker", "vs", "mpc(horizon=-5)"], ["horizon=-5", "out of range"]),
        (["play", "mprl(horizon=100000000)", "vs", "cpu"], ["horizon=100000000", "out of range"]),
        (["play", "dqn(lr=-inf)", "vs", "cpu"], ["lr=-inf", "finite"]),
        (["play", "random(actions=0)", "vs", "cpu"], ["actions=0", "out of range"]),
        (["tournament", "--agents", "tracker,ql(gamma=nan)"], ["gamma=nan"]),
        (["tournament", "--agents", "tracker,mpc(effort=-1)"], ["effort=-1.0"]),
        (["pendulum", "--agents", "mprl(alpha=nan)"], ["alpha=nan", "finite"]),
        (["pendulum", "--agents", "mpc(horizon=-1)"], ["horizon=-1", "out of range"]),
        (["pendulum", "--agents", "ql(epsilon=-inf)"], ["epsilon=-inf"]),
        (["pendulum", "--agents", "dqn(lr=nan)"], ["lr=nan"]),
        (["pendulum", "--agents", "mpc(horizon=100000000)"], ["horizon=100000000"]),
        (["train", "ql(alpha=nan)", "--episodes", "1"], ["alpha=nan"]),
        (["play", "tracker", "vs", "random", "--sticky", "nan"], ["--sticky"]),
        (["play", "tracker", "vs", "random", "--points", "-3"], ["--points must be at least 1"]),
        (["tournament", "--agents", "tracker,random", "--rating-interval", "-1"], ["--rating-interval"]),
        (["tournament", "--agents", ""], ["at least two players"]),
        (["results", "/nonexistent/t.db"], ["no results file"]),
    ],
)
def test_bad_values_in_every_world_are_one_line(args: list[str], words: list[str]) -> None:
    refused(arena(*args), *words)


def test_bad_values_in_a_batch_config_are_one_line(tmp_path: Path) -> None:
    config = tmp_path / "bad.toml"
    config.write_text(BATCH.replace('"tracker", "random"]\npoints', '"tracker(deadzone=nan)", "random"]\npoints', 1))
    refused(arena("batch", config, "--out", tmp_path / "out"), "deadzone=nan")
    assert not (tmp_path / "out").exists()


def test_files_that_are_not_results_are_one_line(tmp_path: Path) -> None:
    text = tmp_path / "notes.db"
    text.write_text("my notes, not a database")
    refused(arena("results", text), "not an SQLite results file")
    refused(arena("tournament", "--agents", "tracker,random", "--db", text), "not an SQLite results file")
    assert text.read_text() == "my notes, not a database"
    other = tmp_path / "other.db"
    with sqlite3.connect(other) as connection:
        connection.execute("CREATE TABLE mine (x)")
    refused(arena("results", other), "not an MPRL Arena results file")
    refused(arena("results", tmp_path), "no results file")
