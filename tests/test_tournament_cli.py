"""``arena tournament`` and ``arena results`` end to end, and every bad input: one line, exit code 2,
nothing overwritten."""

from __future__ import annotations

import csv
import json
import shutil

import pytest

from tests.helpers import arena, refused
from tournaments.competitions.executors import LocalExecutor, run_job
from tournaments.results.store import ResultStore

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses

AGENTS = "tracker,random,cpu"
TINY = ["--games", "1", "--points", "2", "--seed", "4", "--workers", "2"]


@pytest.fixture(scope="module")
def played(tmp_path_factory):
    """One real tournament, its JSON report and CSV standings."""
    folder = tmp_path_factory.mktemp("cli")
    result = arena("tournament", "--agents", AGENTS, *TINY, "--db", folder / "t.db", "--json", folder / "t.json",
                   "--csv", folder / "t.csv")  # fmt: skip
    assert result.exit_code == 0, result.output
    return folder, result.stdout


def test_tournament_prints_standings_and_writes_reports(played):
    folder, output = played
    assert "tournament 1 in" in output and "4 matches" in output
    assert "head to head" in output
    report = json.loads((folder / "t.json").read_text())
    assert report["tournament"]["config"]["players"] == ["tracker", "random", "cpu"]
    assert report["tournament"]["matches_finished"] == report["tournament"]["matches_scheduled"] == 4
    assert sorted((m["right"], m["left"]) for m in report["matches"]) == [
        ("random", "cpu"), ("random", "tracker"), ("tracker", "cpu"), ("tracker", "random")
    ]  # fmt: skip
    assert all(len(m["games"]) == (2 if m["left"] == "cpu" else 1) for m in report["matches"])
    assert (folder / "t.csv").stat().st_mode & 0o044 == (folder / "t.db").stat().st_mode & 0o044  # like any new file
    standings = list(csv.DictReader((folder / "t.csv").open()))
    assert [row["player"] for row in standings] == [row["player"] for row in report["standings"]]
    games = {row["player"]: sum(int(row[k]) for k in ("wins", "draws", "losses")) for row in standings}
    assert games == {"tracker": 4, "random": 4, "cpu": 4}


def test_rerun_resumes_nothing_left_and_results_shows_the_same(played):
    folder, output = played
    again = arena("tournament", "--agents", AGENTS, *TINY, "--db", folder / "t.db")
    assert again.exit_code == 0 and "4 of 4 matches already played" in again.stdout
    shown = arena("results", folder / "t.db", "--json", folder / "shown.json")
    assert shown.exit_code == 0, shown.output
    tables = output[output.index("tournament 1:") : output.index("report written")]
    assert tables in shown.stdout
    first, second = (json.loads((folder / name).read_text()) for name in ("t.json", "shown.json"))
    assert first["standings"] == second["standings"] and first["matches"] == second["matches"]


def test_another_config_adds_a_tournament_and_new_plays_one_again(played, tmp_path):
    db = tmp_path / "t.db"
    shutil.copy(played[0] / "t.db", db)
    other = arena("tournament", "--agents", "tracker,cpu", *TINY, "--db", db)
    assert other.exit_code == 0 and "tournament 2 in" in other.stdout
    again = arena("tournament", "--agents", AGENTS, *TINY, "--db", db, "--new")
    assert again.exit_code == 0 and "tournament 3 in" in again.stdout
    with ResultStore(db, readonly=True) as store:
        first, second, third = store.tournaments()
        assert len(store.matches(first.id)) == len(store.matches(third.id)) == 4 and len(store.matches(second.id)) == 1
    shown = arena("results", db, "--tournament", "1").stdout
    assert "tournament 1:" in shown and "holds tournaments 1, 2, 3" in " ".join(shown.split())
    refused(arena("results", db, "--tournament", "9"), "no tournament 9")


def test_the_headline_command_runs_as_typed_on_a_default_results_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    first = arena("tournament", "--agents", "tracker,random", "--games", "1", "--points", "1")
    assert first.exit_code == 0, first.output
    assert "arena-results.sqlite" in first.stdout and (tmp_path / "arena-results.sqlite").is_file()
    again = arena("tournament", "--agents", "tracker,random", "--games", "1", "--points", "1")
    assert again.exit_code == 0 and "2 of 2 matches already played" in again.stdout
    shown = arena("results")
    assert shown.exit_code == 0 and "tournament 1:" in shown.stdout


def test_a_failed_match_is_named_and_the_exit_code_is_1(tmp_path, monkeypatch):
    def broken(*_args, **_kwargs):
        raise RuntimeError("the emulator broke")

    monkeypatch.setattr("tournaments.competitions.schedule.play_match", broken)
    monkeypatch.setattr(LocalExecutor, "run", lambda _self, jobs: map(run_job, jobs))  # the patched loop runs
    result = arena("tournament", "--agents", "tracker,random", *TINY[:4], "--workers", "1", "--db", tmp_path / "t.db")
    assert result.exit_code == 1
    printed = " ".join(result.stdout.split())
    assert "failed: tracker (right) vs random (left): RuntimeError: the emulator broke" in printed
    assert "2 match(es) failed" in result.stdout


@pytest.mark.parametrize(
    ("options", "words"),
    [
        (["--agents", "tracker,trackr"], ["unknown pong agent 'trackr'"]),
        (["--agents", "tracker,random,tracker"], ["tracker given more than once"]),
        (["--agents", "tracker"], ["at least two players"]),
        (["--agents", "tracker(speed=2),cpu"], ["no parameter 'speed'"]),
        (["--agents", "tracker@missing.json,cpu"], ["the checkpoint of tracker@missing.json does not exist"]),
        (["--agents", AGENTS, "--games", "0"], ["--games must be at least 1"]),
        (["--agents", AGENTS, "--workers", "0"], ["--workers must be at least 1"]),
        (["--agents", AGENTS, "--backend", "slurm"], ["unknown backend 'slurm'"]),
    ],
)
def test_bad_options_are_one_line_and_create_nothing(tmp_path, options, words):
    refused(arena("tournament", *options, "--db", tmp_path / "t.db"), *words)
    assert list(tmp_path.iterdir()) == []


def test_bad_files_are_refused_untouched(tmp_path):
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes\n")
    refused(arena("tournament", "--agents", AGENTS, "--db", notes), "not an SQLite results file")
    refused(arena("tournament", "--agents", AGENTS, "--db", tmp_path / "missing" / "t.db"), "does not exist")
    refused(arena("tournament", "--agents", AGENTS, "--db", tmp_path), "is a directory")
    refused(arena("tournament", "--agents", AGENTS, "--db", tmp_path / "t.db", "--json", notes), "already exists")
    refused(arena("results", tmp_path / "absent.db"), "no results file")
    refused(arena("results", notes), "not an SQLite results file")
    assert notes.read_text() == "my notes\n"
    assert sorted(path.name for path in tmp_path.iterdir()) == ["notes.txt"]


def test_a_gauntlet_shares_the_store_the_ratings_and_the_resume(tmp_path):
    db = tmp_path / "g.db"
    args = ["tournament", "--gauntlet", "tracker", "--agents", "random,cpu", *TINY, "--db", db]
    first = arena(*args)
    assert first.exit_code == 0, first.output
    assert "gauntlet of tracker" in first.stdout and "3 matches" in first.stdout
    again = arena(*args)
    assert again.exit_code == 0 and "3 of 3 matches already played" in again.stdout
    with ResultStore(db, readonly=True) as store:
        (stored,) = store.tournaments()
        assert stored.config.gauntlet == "tracker"
        assert sorted(m.key for m in store.matches(stored.id)) == [
            ("random", "tracker"), ("tracker", "cpu"), ("tracker", "random")
        ]  # fmt: skip


def test_standings_are_shown_as_the_tournament_goes(tmp_path):
    result = arena("tournament", "--agents", AGENTS, *TINY[:4], "--workers", "1", "--rating-interval", "2",
                   "--db", tmp_path / "r.db")  # fmt: skip
    assert result.exit_code == 0, result.output
    lines = [line for line in result.stdout.splitlines() if line.startswith("standings after")]
    assert [line.split(":")[0] for line in lines] == ["standings after 2/4 matches", "standings after 4/4 matches"]
    assert all(player in lines[-1] for player in AGENTS.split(","))
    refused(arena("tournament", "--agents", AGENTS, "--rating-interval", "-1", "--db", tmp_path / "x.db"), "-1")
