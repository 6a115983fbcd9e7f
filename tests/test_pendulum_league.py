"""The pendulum league: the same seeded episodes for every player, its statistics, table, JSON and plots."""

from __future__ import annotations

import json
import sqlite3

import pytest

from arena.cli.app import app
from tests.helpers import runner
from tournaments.competitions.league import LeagueError, league_config, run_league
from tournaments.reports.figures.league import write_plots
from tournaments.results.database import APPLICATION_ID
from tournaments.results.league import LeagueResult
from tournaments.results.schema import SCHEMA_VERSION
from tournaments.results.statistics import mean_ci95
from tournaments.results.store import ResultStore

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses

PNG = b"\x89PNG\r\n\x1a\n"


def league(tmp_path, agents: list[str], episodes: int, seeds: int, max_steps: int = 1000, **callbacks) -> LeagueResult:
    """A league played into a new results file of its own."""
    with ResultStore(tmp_path / f"league-{len(list(tmp_path.glob('league-*')))}.db") as store:
        return run_league(league_config(agents, episodes, seeds, 0, max_steps), store, **callbacks)


def test_mean_ci95_is_the_student_t_interval():
    mean, half_width = mean_ci95([1.0, 2.0, 3.0])
    assert mean == 2.0 and half_width == pytest.approx(4.302653 / 3**0.5, rel=1e-5)
    assert mean_ci95([5.0]) == (5.0, None)


def test_small_league_scores_every_player_on_the_same_episodes(tmp_path):
    seen: list[tuple[str, int, int]] = []
    result = league(tmp_path, ["mprl", "ql", "mpc"], 2, 2, 300, on_episode=lambda *a: seen.append(a[:3]))
    assert len(seen) == 3 * 2 * 2
    mpc = result.player("mpc")
    assert mpc.violations == 0 and mpc.falls == 0 and mpc.first_clean_episodes == [1, 1]
    for player in result.players:
        assert [len(run) for run in player.runs] == [2, 2]
        assert all(e.steps == 300 for e in player.episodes)
        assert len(player.theta) == 2 * 300  # θ of run 0's episodes back to back
        summary = player.summary()
        assert summary["ci_over"] == "seeds" and summary["reward_ci95"] is not None
        assert 0 <= summary["band_share"] <= 1
        assert summary["violations"] == sum(e.violations for e in player.episodes)
    # the same seeds give the same initial states to every player: the first θ after one step matches
    # within the effect of one step's different command (< 0.5°), and a second league is identical
    first_thetas = [round(p.theta[0]) for p in result.players]
    assert max(first_thetas) - min(first_thetas) <= 1
    again = league(tmp_path, ["mpc"], 2, 2, 300)
    assert again.player("mpc").runs == mpc.runs
    assert result.player("mprl").episodes[0].stats["mpc_share"] >= 0
    (tmp_path / "plots").mkdir()
    paths = write_plots(result, tmp_path / "plots")
    assert [p.name for p in paths] == ["theta.png", "violations.png"]
    assert all(p.read_bytes().startswith(PNG) and p.stat().st_size > 10_000 for p in paths)


def test_league_refuses_duplicates_and_bad_counts():
    with pytest.raises(LeagueError):
        league_config(["ql", "ql"], episodes=1, seeds=1, seed=0, max_steps=10)
    with pytest.raises(LeagueError):
        league_config(["ql"], episodes=0, seeds=1, seed=0, max_steps=10)


def test_arena_pendulum_prints_the_table_and_writes_json_and_plots(tmp_path):
    out, plots = tmp_path / "league.json", tmp_path / "plots"
    plots.mkdir()
    args = ["pendulum", "--agents", "mprl(r_agree=0.3),ql", "--episodes", "2", "--seeds", "1", "--max-steps", "200"]
    result = runner.invoke(app, [*args, "--json", str(out), "--plots", str(plots)])
    assert result.exit_code == 0, result.output
    assert "pendulum league: 2 episodes × 1 seeds of 200 steps" in result.output and "violations" in result.output
    document = json.loads(out.read_text())
    players = document["league"]["players"]
    assert [p["spec"] for p in players] == ["mprl(r_agree=0.3)", "ql"]
    assert players[0]["summary"]["ci_over"] == "episodes" and len(players[1]["runs"][0]) == 2
    assert (plots / "theta.png").read_bytes().startswith(PNG)
    again = runner.invoke(app, [*args, "--json", str(out)])
    assert again.exit_code == 2 and "already exists" in again.output


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--agents", "mprl,tracker"], "unknown pendulum agent 'tracker'"),
        (["--agents", "ql(alpha=2)"], "alpha"),
        (["--episodes", "0"], "--episodes must be at least 1"),
        (["--plots", "/dev/null"], "not a directory"),  # a new folder is made; a file is refused
        (["--agents", "ql,ql"], "distinct"),
    ],
)
def test_arena_pendulum_bad_input_is_one_line_and_exit_code_2(args, message):
    result = runner.invoke(app, ["pendulum", "--episodes", "1", "--seeds", "1", "--max-steps", "10", *args])
    assert result.exit_code == 2
    assert message in result.output


def test_league_is_stored_beside_tournaments_and_the_same_command_reads_it_back(tmp_path):
    db = tmp_path / "results.sqlite"
    args = ["pendulum", "--agents", "ql,mpc", "--episodes", "2", "--seeds", "2", "--max-steps", "100", "--db", str(db)]
    first = runner.invoke(app, args)
    assert first.exit_code == 0, first.output
    assert "league 1 stored" in first.output
    again = runner.invoke(app, args)  # the same config: nothing left to play, the stored league is shown
    assert again.exit_code == 0 and "8 of 8 episodes already played" in again.output
    other = runner.invoke(app, [*args[:-2], "--seed", "1", "--db", str(db)])
    assert other.exit_code == 0 and "league 2 stored" in other.output  # another config: another league
    with ResultStore(db, readonly=True) as store:
        assert [stored.id for stored in store.leagues()] == [1, 2]
        assert store.tournaments() == []  # the tournament tables are there, and empty
        stored = store.league(1)
    rerun = league(tmp_path, ["ql", "mpc"], 2, 2, 100)
    assert [p.runs for p in stored.players] == [p.runs for p in rerun.players]
    assert [p.theta for p in stored.players] == [p.theta for p in rerun.players]
    with sqlite3.connect(db) as connection:
        assert connection.execute("SELECT count(*) FROM league_episode").fetchone()[0] == 2 * (2 * 2 * 2)


def test_a_results_file_of_another_schema_version_is_refused_before_the_league_runs(tmp_path):
    """A results file whose header names another schema version (here 0, a file made without one) is refused
    in one line naming it and both versions, and left as it was."""
    db = tmp_path / "other.sqlite"
    with sqlite3.connect(db) as connection:
        connection.executescript(
            f"PRAGMA application_id = {APPLICATION_ID};"
            "CREATE TABLE league (id INTEGER PRIMARY KEY, config TEXT NOT NULL, stored_at TEXT NOT NULL);"
        )
    connection.close()
    before = db.read_bytes()
    result = runner.invoke(app, ["pendulum", "--agents", "mpc", "--episodes", "1", "--seeds", "1", "--db", str(db)])
    assert result.exit_code == 2, result.output
    said = f"{db} is a results file of schema version 0; this arena reads schema version {SCHEMA_VERSION}"
    assert said in " ".join(result.output.split()) and "Traceback" not in result.output
    assert db.read_bytes() == before


def test_a_file_that_is_not_a_results_store_is_refused_before_the_league_runs(tmp_path):
    other = tmp_path / "other.sqlite"
    with sqlite3.connect(other) as connection:
        connection.execute("CREATE TABLE mine (x)")
    result = runner.invoke(app, ["pendulum", "--agents", "ql", "--episodes", "1", "--seeds", "1", "--db", str(other)])
    assert result.exit_code == 2 and "not an MPRL Arena results file" in result.output
