"""Bad values in every world (players' parameters, options, batch configs, files that are not results files)
are one ``error:`` line on stderr with exit code 2."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from tests.helpers import TWO_JOBS_BATCH, arena, refused

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses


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
    bad_player = '"tracker(deadzone=nan)", "random"]\npoints'
    config.write_text(TWO_JOBS_BATCH.replace('"tracker", "random"]\npoints', bad_player, 1))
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
