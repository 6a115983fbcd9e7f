"""The CLI's conventions: ``--version``, ``--json -`` and ``--csv -`` keep status lines out of standard output,
tables fit 80 columns, output folders are made, and a file in their way is one ``error:`` line."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import pytest

from arena import __version__
from tests.helpers import (
    ONE_QUICK_GAME,
    arena,
    refused,
)

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses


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
    result = arena("tournament", "--agents", ",".join(players), *ONE_QUICK_GAME, "--db", db)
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
