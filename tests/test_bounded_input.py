"""Bounded, checked input at the CLI (the real commands, the real files): counts with an upper bound, a
path too long for the filesystem, config files that are not UTF-8, nested too deep or endless, more workers
than cores, and resume keys that mean the run (−0.0 is 0.0)."""

from __future__ import annotations

import io
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy
import pytest
from typer.testing import CliRunner

from arena.cli.app import app

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()
PAIR = ["--agents", "random,tracker", "--games", "1", "--points", "1", "--max-steps", "200", "--workers", "1"]


def arena(*args: object):
    return runner.invoke(app, [str(arg) for arg in args])


def one_line(result, *words: str) -> None:
    assert result.exit_code == 2, result.output
    assert result.stderr.count("\n") == 1 and result.stderr.startswith("error: "), result.stderr
    assert "Traceback" not in result.output
    for word in words:
        assert word in result.stderr, result.stderr


def test_counts_have_an_upper_bound_stated_in_help(tmp_path: Path) -> None:
    one_line(arena("tournament", *PAIR, "--games", 10**12, "--db", tmp_path / "t.db"), "--games must be at most 100000")
    one_line(arena("play", "random", "vs", "tracker", "--points", 10**5), "--points must be at most 99")
    one_line(arena("experiment", "fig3", "--seeds", 10**6, "--out", tmp_path / "e"), "--seeds must be at most 10000")
    assert not (tmp_path / "t.db").exists() and not (tmp_path / "e").exists()
    assert "1-100000" in arena("tournament", "--help").output


def test_a_path_too_long_is_one_line(tmp_path: Path) -> None:
    long = tmp_path / ("x" * 300 + ".db")
    one_line(arena("tournament", *PAIR, "--db", long), "file name too long")
    one_line(arena("results", long), "file name too long")


@pytest.mark.parametrize(
    ("content", "said"),
    [
        (b"workers = 1\n\xff\xfe\n", "is not UTF-8 text"),
        (b"x = " + b"[" * 5000 + b"]" * 5000 + b"\n", "nested too deep"),
    ],
    ids=["not-utf8", "nested"],
)
def test_a_batch_config_that_is_no_config_is_one_line(tmp_path: Path, content: bytes, said: str) -> None:
    config = tmp_path / "batch.toml"
    config.write_bytes(content)
    one_line(arena("batch", config, "--out", tmp_path / "out"), said)


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero")
def test_an_endless_batch_config_is_refused_without_reading_it_all() -> None:
    one_line(arena("batch", "/dev/zero"), "larger than 1000000 bytes")


def test_more_workers_than_cores_is_allowed_with_a_warning(tmp_path: Path) -> None:
    workers = (os.cpu_count() or 1) + 1
    args = ["--agents", "random,tracker", "--games", "1", "--points", "1", "--max-steps", "200"]
    command = [sys.executable, "-m", "arena.cli.app", "tournament", *args, "--workers", str(workers)]
    environment = {**os.environ, "PYTHONPATH": str(ROOT)}
    result = subprocess.run([*command, "--db", str(tmp_path / "t.db")], capture_output=True, text=True, env=environment,
                            cwd=ROOT, timeout=120, check=False)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert f"warning: --workers {workers} is more than the {workers - 1} cores here" in result.stderr


def test_minus_zero_sticky_resumes_the_tournament_of_zero(tmp_path: Path) -> None:
    db = tmp_path / "t.db"
    assert arena("tournament", *PAIR, "--sticky", "0.0", "--db", db).exit_code == 0
    again = arena("tournament", *PAIR, "--sticky", "-0.0", "--db", db)
    assert again.exit_code == 0 and "2 of 2 matches already played" in again.stdout, again.stdout


def test_a_q_table_is_checked_before_any_array_is_allocated(tmp_path: Path) -> None:
    forged = tmp_path / "forged.npz"
    header = {"descr": "<f8", "fortran_order": False, "shape": (800_000_000_000,)}  # 5.8 TiB
    buffer = io.BytesIO()
    numpy.lib.format.write_array_header_1_0(buffer, header)
    with zipfile.ZipFile(forged, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("states.npy", buffer.getvalue())  # the header alone: a forged file needs no data
    one_line(arena("play", f"ql@{forged}", "vs", "random", "--points", "1"), "declares 6400000000000 bytes")
    text = tmp_path / "table.txt"
    text.write_text("not a table\n")
    one_line(arena("play", f"ql@{text}", "vs", "random", "--points", "1"), "not an .npz file")
    assert "allow_pickle" not in arena("play", f"ql@{text}", "vs", "random").stderr
