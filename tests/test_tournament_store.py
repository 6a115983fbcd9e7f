"""The SQLite results store on real files: round trip, resume, config refusal, files it must not touch."""

from __future__ import annotations

import sqlite3
from collections.abc import Iterator
from dataclasses import replace
from itertools import islice

import pytest

from tournaments.competitions.executors import run_job
from tournaments.competitions.roundrobin import run_tournament
from tournaments.competitions.schedule import MatchTask, schedule
from tournaments.play.rules import GameRules
from tournaments.results.configs import LeagueConfig, TournamentConfig, TrainingConfig
from tournaments.results.database import StoreError
from tournaments.results.records import MatchRecord
from tournaments.results.schema import SCHEMA_VERSION
from tournaments.results.store import ResultStore

CONFIG = TournamentConfig(
    ("random", "tracker", "cpu"), games=1, seed=5, rules=GameRules(2, 2000, timing="simultaneous"), learn=False
)


class InProcess:
    """Plays the real matches in this process, one after the other, and notes which it was given;
    ``stop_after`` ends the run early, as a killed driver would."""

    def __init__(self, stop_after: int | None = None) -> None:
        self.stop_after = stop_after
        self.given: list[MatchTask] = []

    def run(self, tasks: list[MatchTask]) -> Iterator[MatchRecord]:
        self.given = list(tasks)
        return islice(map(run_job, tasks), self.stop_after)


def stored(db) -> list[tuple]:
    """Every stored match and its games, without wall times, in a fixed order."""
    with ResultStore(db, readonly=True) as store:
        (tournament,) = store.tournaments()
        matches = store.matches(tournament.id)
    rows = [
        (m.right, m.left, m.seed, m.error, [(g.points, g.steps, g.truncated, g.stats) for g in m.games])
        for m in matches
    ]
    return sorted(rows)


@pytest.fixture(scope="module")
def full_run(tmp_path_factory) -> list[tuple]:
    db = tmp_path_factory.mktemp("full") / "full.db"
    run_tournament(db, CONFIG, InProcess())
    return stored(db)


def test_match_round_trip(tmp_path):
    task = schedule(CONFIG)[0]
    played = run_job(task)
    failed = MatchRecord("random(actions=7)", "cpu", 3, [], 0.25, "Traceback ...\nIndexError: boom")
    with ResultStore(tmp_path / "r.db") as store:
        tournament = store.start(CONFIG)
        store.record(tournament, played)
        store.record(tournament, failed)
    with ResultStore(tmp_path / "r.db", readonly=True) as store:
        assert store.tournaments() == [tournament]
        assert tournament.config == CONFIG and tournament.config_hash == CONFIG.digest()
        assert store.matches(tournament.id) == [played, failed]
    assert len(played.games) == task.games and all(max(g.points.values()) == 2 for g in played.games)
    with sqlite3.connect(tmp_path / "r.db") as db:
        assert db.execute("PRAGMA journal_mode").fetchone() == ("wal",)
        rewards = db.execute("SELECT game_reward, right_points - left_points FROM game").fetchall()
        assert rewards and all(reward == difference for reward, difference in rewards)


def test_a_match_cannot_be_stored_twice(tmp_path):
    record = MatchRecord("random", "cpu", 1, [], 0.0, "failed")
    with ResultStore(tmp_path / "r.db") as store:
        tournament = store.start(CONFIG)
        store.record(tournament, record)
        with pytest.raises(StoreError, match="already recorded"):
            store.record(tournament, record)
        assert len(store.matches(tournament.id)) == 1


def test_resume_plays_exactly_the_missing_matches(tmp_path, full_run):
    db = tmp_path / "resumed.db"
    run_tournament(db, CONFIG, InProcess(stop_after=2))
    first_part = stored(db)
    assert len(first_part) == 2
    resumed = InProcess()
    run_tournament(db, CONFIG, resumed)
    done = {(row[0], row[1]) for row in first_part}
    assert sorted(task.key for task in resumed.given) == sorted(
        task.key for task in schedule(CONFIG) if task.key not in done
    )
    assert stored(db) == full_run
    again = InProcess()
    run_tournament(db, CONFIG, again)
    assert again.given == [] and stored(db) == full_run


def test_another_config_is_another_tournament_and_new_plays_one_again(tmp_path):
    db = tmp_path / "r.db"
    record = MatchRecord("random", "cpu", 1, [], 0.0, "failed")
    with ResultStore(db) as store:
        first = store.start(CONFIG)
        store.record(first, record)
    other = replace(CONFIG, games=2, seed=6)
    with ResultStore(db) as store:
        second = store.start(other)
        assert second.id == first.id + 1 and store.matches(second.id) == []
        assert store.matches(first.id) == [record]
        assert store.start(CONFIG) == first  # the same config resumes its own tournament
        assert store.start(other) == second
        third = store.start(CONFIG, new=True)  # the same config again, as a new tournament
        assert third.id == second.id + 1 and store.tournament() == third and store.start(CONFIG) == third


def test_files_that_are_not_results_are_refused_untouched(tmp_path):
    text = tmp_path / "notes.db"
    text.write_text("not a database\n" * 100)
    with pytest.raises(StoreError, match="not an SQLite results file"):
        ResultStore(text)
    assert text.read_text() == "not a database\n" * 100
    foreign = tmp_path / "foreign.db"
    with sqlite3.connect(foreign) as db:
        db.execute("CREATE TABLE things (x)")
    before = foreign.read_bytes()
    with pytest.raises(StoreError, match="not an MPRL Arena results file"):
        ResultStore(foreign)
    assert foreign.read_bytes() == before
    with pytest.raises(StoreError, match="does not exist"):
        ResultStore(tmp_path / "missing" / "r.db")
    with pytest.raises(StoreError, match="is a directory"):
        ResultStore(tmp_path)
    with pytest.raises(StoreError, match="no results file"):
        ResultStore(tmp_path / "absent.db", readonly=True)
    (tmp_path / "empty.db").touch()
    with pytest.raises(StoreError, match="holds no tournament"):
        ResultStore(tmp_path / "empty.db", readonly=True)
    assert not (tmp_path / "absent.db").exists()


def user_version(db) -> int:
    with sqlite3.connect(db) as connection:
        version = connection.execute("PRAGMA user_version").fetchone()[0]
    connection.close()
    return version


def test_a_file_says_its_schema_version_and_one_of_another_version_is_refused_untouched(tmp_path):
    db, empty = tmp_path / "r.db", tmp_path / "empty.db"
    with ResultStore(db) as store:
        store.start(CONFIG)
    empty.touch()  # an empty file given as the results file is set up as a new one
    with ResultStore(empty) as store:
        assert store.tournaments() == []
    assert user_version(db) == user_version(empty) == SCHEMA_VERSION >= 1
    with sqlite3.connect(db) as connection:
        connection.execute(f"PRAGMA user_version = {SCHEMA_VERSION + 1}")
    connection.close()
    before = db.read_bytes()
    said = (
        f"{db} is a results file of schema version {SCHEMA_VERSION + 1}; "
        f"this arena reads schema version {SCHEMA_VERSION}"
    )
    for readonly in (False, True):
        with pytest.raises(StoreError) as refused:
            ResultStore(db, readonly=readonly)
        assert str(refused.value) == said
    assert db.read_bytes() == before


def test_one_start_for_every_kind_of_run_keys_each_by_its_config_digest(tmp_path):
    league = LeagueConfig(("mpc",), episodes=1, seeds=1, seed=0, max_steps=50)
    training = TrainingConfig("ql", "cpu", 1, None, 0, GameRules(1, 200, timing="simultaneous"), 0, 0)
    with ResultStore(tmp_path / "r.db") as store:
        runs = [store.start(config) for config in (CONFIG, league, training)]
        assert [(run.kind, run.id, run.owner) for run in runs] == [
            ("tournament", 1, "tournament/1"),
            ("league", 1, "league/1"),
            ("training", 1, "training/1"),
        ]
        assert [run.config_hash for run in runs] == [config.digest() for config in (CONFIG, league, training)]
        assert [store.start(run.config) for run in runs] == runs  # the same config resumes its run
        again = store.start(league, new=True)
        assert again.id == 2 and store.leagues() == [runs[1], again] and store.start(league) == again
        assert store.tournaments() == [runs[0]] and store.trainings() == [runs[2]]
