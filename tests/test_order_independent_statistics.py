"""The statistics of a tournament do not depend on the order in which its matches finished, nor on its number
of workers; a negative seed gives a readable results file."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from tests.helpers import (
    arena,
)
from tournaments.competitions.roundrobin import load_report
from tournaments.reports.tables import report_to_dict
from tournaments.results.standings import tally
from tournaments.results.store import ResultStore

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses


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
