"""Forged checkpoints and stored files are one line each: a Q-table whose header array declares terabytes, a
header nested ten thousand deep, a DQN checkpoint holding sparse tensors or tensors on the ``meta`` device, a
batch job's JSON whose fields have other types, a folder claim nested too deeply."""

from __future__ import annotations

import io
import json
import sqlite3
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch

from agents import registry
from agents.base import CheckpointError
from arena.core.files import MAX_JSON_DEPTH, parse_json
from arena.core.folders import MARKER
from tests.helpers import arena, copy_of, refused

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses

DEEP = "[" * 10_000 + "]" * 10_000
ONE_PLAY_JOB = '[[jobs]]\nkind = "play"\nname = "p"\nplayers = ["tracker", "random"]\ngames = 2\npoints = 1\n'


def forged_table(folder: Path, member: str, content: bytes) -> Path:
    """A real (empty) Q-table of ``ql`` with one member of its ``.npz`` replaced by ``content``."""
    real, forged = folder / "real.ckpt", folder / f"forged-{member}"
    registry.create("ql@fresh", world="pendulum").save(real)
    with zipfile.ZipFile(real) as archive, zipfile.ZipFile(forged, "w", zipfile.ZIP_DEFLATED) as out:
        for name in archive.namelist():
            out.writestr(name, content if name == member else archive.read(name))
    return forged


def npy_header(shape: tuple[int, ...], descr: str) -> bytes:
    """An ``.npy`` header declaring ``shape`` of ``descr``, with a few bytes of data after it."""
    buffer = io.BytesIO()
    np.lib.format.write_array_header_1_0(buffer, {"descr": descr, "fortran_order": False, "shape": shape})
    return buffer.getvalue() + b"x" * 16


def test_json_nested_deeper_than_the_bound_is_refused_before_it_is_parsed() -> None:
    bound = "[" * MAX_JSON_DEPTH + "]" * MAX_JSON_DEPTH
    assert parse_json(bound) == parse_json(json.dumps(json.loads(bound)))
    assert parse_json('{"a": "[[[[\\"[[["}') == {"a": '[[[["[[['}  # brackets in strings do not nest
    with pytest.raises(ValueError, match=f"nested deeper than {MAX_JSON_DEPTH} levels"):
        parse_json("[" * (MAX_JSON_DEPTH + 1) + "]" * (MAX_JSON_DEPTH + 1))


@pytest.mark.parametrize(
    ("member", "content", "said"),
    [
        ("header.npy", npy_header((10**12,), "<U1"), r"header\.npy declares 4000000000000 bytes"),
        ("values.npy", npy_header((10**6, 10**6), "<f8"), r"values\.npy declares 8000000000000 bytes"),
        ("header.npy", None, f"nested deeper than {MAX_JSON_DEPTH} levels"),
    ],
)
def test_a_forged_q_table_is_one_checkpoint_error_before_anything_is_allocated(
    tmp_path: Path, member: str, content: bytes | None, said: str
) -> None:
    if content is None:
        buffer = io.BytesIO()
        np.save(buffer, np.array(DEEP))
        content = buffer.getvalue()
    path = forged_table(tmp_path, member, content)
    with pytest.raises(CheckpointError, match=said) as raised:
        registry.create("ql@fresh", world="pendulum").load(path)
    assert str(raised.value).count(str(path)) == 1


@pytest.mark.parametrize(
    ("forge", "said"),
    [
        (lambda tensor: tensor.to_sparse(), "is a torch.sparse_coo tensor on the cpu device"),
        (lambda tensor: torch.empty_like(tensor, device="meta"), "is a torch.strided tensor on the meta device"),
    ],
)
def test_a_dqn_checkpoint_holds_only_dense_cpu_tensors(tmp_path: Path, forge, said: str) -> None:
    real, forged = tmp_path / "real.pt", tmp_path / "forged.pt"
    registry.create("dqn@fresh", world="pendulum").save(real)
    payload = torch.load(real, weights_only=True)
    first = next(iter(payload["q_network"]))
    payload["q_network"] = payload["q_network"] | {first: forge(payload["q_network"][first])}
    torch.save(payload, forged)
    result = arena("pendulum", "--agents", f"dqn@{forged}", "--episodes", "1", "--seeds", "1", "--max-steps", "10")
    refused(result, f"{forged} is corrupt: q_network entry {first!r} {said}, not a dense tensor on the CPU")


def test_a_forged_play_job_json_is_one_line_naming_its_first_bad_field(tmp_path: Path) -> None:
    config, out = tmp_path / "b.toml", tmp_path / "out"
    config.write_text(ONE_PLAY_JOB)
    assert arena("batch", config, "--out", out).exit_code == 0
    good = json.loads((out / "p.json").read_text())
    forgeries = {
        "match.games.0.points: Input should be a valid dictionary": ("points", [1, 0]),
        "match.games.0.points.right: Input should be a valid integer": ("points", {"right": "1", "left": 0}),
        "match.games.0.stats: Input should be a valid dictionary": ("stats", []),
        "match.games.0.steps: Input should be a valid integer": ("steps", None),
    }
    for said, (field, value) in forgeries.items():
        document = json.loads(json.dumps(good))
        document["match"]["games"][0][field] = value
        (out / "p.json").write_text(json.dumps(document))
        refused(arena("batch", config, "--out", out), f"cannot read {out / 'p.json'} ({said}")
    (out / "p.json").write_text(DEEP)
    refused(arena("batch", config, "--out", out), f"nested deeper than {MAX_JSON_DEPTH} levels")
    (out / "p.json").write_text(json.dumps(good))
    assert arena("batch", config, "--out", out).exit_code == 0


def test_a_folder_claim_nested_too_deeply_is_one_line(tmp_path: Path) -> None:
    config, out = tmp_path / "b.toml", tmp_path / "out"
    config.write_text(ONE_PLAY_JOB)
    out.mkdir()
    (out / MARKER).write_text(DEEP)
    refused(arena("batch", config, "--out", out), f"cannot read {out / MARKER}", "nested deeper")


def test_a_stored_config_nested_too_deeply_is_one_line(results_db: Path, tmp_path: Path) -> None:
    db = copy_of(results_db, tmp_path)
    with sqlite3.connect(db) as connection:
        connection.execute("UPDATE tournament SET config = ?", (DEEP,))
    connection.close()
    refused(arena("results", db), f"{db} is corrupt: a stored config is not JSON", "nested deeper")
