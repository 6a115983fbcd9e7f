"""Files are validated when they are opened: a damaged or forged Q-table, DQN checkpoint, JSON checkpoint or
results file is one ``error:`` line on stderr with exit code 2, and the file is left as it is.

Some cases need a read-only folder or a full filesystem: as root (for whom permissions do not bite) they run
in a private mount namespace (``unshare -m``) with a read-only bind mount or a tiny tmpfs, and are skipped
where that is not possible.
"""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import numpy as np
import pytest
import torch

from agents import registry
from agents.base import CheckpointError
from agents.qlearning.table import QTable
from arena import __version__
from tests.helpers import (
    ONE_QUICK_GAME,
    arena,
    cli,
    copy_of,
    in_mount_namespace,
    refused,
    refused_process,
    replace_stderr,
)

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses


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
    refused(arena("tournament", "--agents", "tracker,random,cpu", *ONE_QUICK_GAME, "--db", db), str(db), "corrupt")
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
