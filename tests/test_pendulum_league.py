"""The pendulum league: the same seeded episodes for every player, its statistics, table, JSON and plots."""

from __future__ import annotations

import json
import sqlite3

import pytest
from typer.testing import CliRunner

from arena.cli.app import app
from tournaments.competitions.league import LeagueError, mean_ci95, run_league
from tournaments.reports.league_figures import write_plots
from tournaments.results.league_store import LeagueStore

runner = CliRunner()
PNG = b"\x89PNG\r\n\x1a\n"


def test_mean_ci95_is_the_student_t_interval():
    mean, half_width = mean_ci95([1.0, 2.0, 3.0])
    assert mean == 2.0 and half_width == pytest.approx(4.302653 / 3**0.5, rel=1e-5)
    assert mean_ci95([5.0]) == (5.0, None)


def test_small_league_scores_every_player_on_the_same_episodes(tmp_path):
    seen: list[tuple[str, int, int]] = []
    result = run_league(
        ["mprl", "ql", "mpc"], episodes=2, seeds=2, max_steps=300, on_episode=lambda *a: seen.append(a[:3])
    )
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
    again = run_league(["mpc"], episodes=2, seeds=2, max_steps=300)
    assert again.player("mpc").runs == mpc.runs
    assert result.player("mprl").episodes[0].stats["mpc_share"] >= 0
    paths = write_plots(result, tmp_path)
    assert [p.name for p in paths] == ["theta.png", "violations.png"]
    assert all(p.read_bytes().startswith(PNG) and p.stat().st_size > 10_000 for p in paths)


def test_league_refuses_duplicates_and_bad_counts():
    with pytest.raises(LeagueError):
        run_league(["ql", "ql"], episodes=1, seeds=1)
    with pytest.raises(LeagueError):
        run_league(["ql"], episodes=0, seeds=1)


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
        (["--agents", "mprl,dqn"], "unknown pendulum agent 'dqn'"),
        (["--agents", "ql(alpha=2)"], "alpha"),
        (["--episodes", "0"], "--episodes must be at least 1"),
        (["--plots", "/nonexistent/dir"], "not a directory"),
        (["--agents", "ql,ql"], "distinct"),
    ],
)
def test_arena_pendulum_bad_input_is_one_line_and_exit_code_2(args, message):
    result = runner.invoke(app, ["pendulum", "--episodes", "1", "--seeds", "1", "--max-steps", "10", *args])
    assert result.exit_code == 2
    assert message in result.output


def test_league_is_stored_beside_tournaments_and_reads_back(tmp_path):
    db = tmp_path / "results.sqlite"
    args = ["pendulum", "--agents", "ql,mpc", "--episodes", "2", "--seeds", "2", "--max-steps", "100", "--db", str(db)]
    for expected_id in (1, 2):  # a second league gets a new row; nothing is replaced
        result = runner.invoke(app, args)
        assert result.exit_code == 0, result.output
        assert f"league {expected_id} stored" in result.output
    with LeagueStore(db, readonly=True) as store:
        assert [league.id for league in store.leagues()] == [1, 2]
        assert store.tournaments() == []  # the tournament tables are there, and empty
        stored = store.league(1)
    rerun = run_league(["ql", "mpc"], episodes=2, seeds=2, max_steps=100)
    assert [p.runs for p in stored.players] == [p.runs for p in rerun.players]
    assert stored.player("ql").summary()["violations"] == rerun.player("ql").summary()["violations"]
    with sqlite3.connect(db) as connection:
        assert connection.execute("SELECT count(*) FROM league_episode").fetchone()[0] == 2 * 2 * 2 * 2


def test_a_file_that_is_not_a_results_store_is_refused_before_the_league_runs(tmp_path):
    other = tmp_path / "other.sqlite"
    with sqlite3.connect(other) as connection:
        connection.execute("CREATE TABLE mine (x)")
    result = runner.invoke(app, ["pendulum", "--agents", "ql", "--episodes", "1", "--seeds", "1", "--db", str(other)])
    assert result.exit_code == 2 and "not an MPRL Arena results file" in result.output
