"""A stored tournament means its players: the checkpoint paths of its specs are stored relative to the
results file, so the same command resumes it from another folder and ``arena replay`` finds them from any
folder, and each checkpoint's content digest is part of its key, so a checkpoint that changed (a player
retrained in place, another shipped checkpoint) is another tournament, never more games of the old one."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from typer.testing import CliRunner

from agents import registry
from agents.shipped import shipped_checkpoint
from arena.cli.app import app
from tournaments.competitions.roundrobin import in_results_file
from tournaments.results.configs import TournamentConfig
from tournaments.results.store import ResultStore

runner = CliRunner()
SHIPPED_QL = shipped_checkpoint("pong", "ql")


def tournament(agents: str, db: str) -> str:
    args = ["tournament", "--agents", agents, "--db", db, "--games", "1", "--points", "1", "--workers", "1"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    return result.output


@pytest.fixture
def run_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """tmp_path/run holding a Q-learner's checkpoint, the working folder tmp_path."""
    assert SHIPPED_QL is not None
    (tmp_path / "run").mkdir()
    shutil.copyfile(SHIPPED_QL, tmp_path / "run" / "ql.ckpt")
    monkeypatch.chdir(tmp_path)
    return tmp_path / "run"


def test_the_same_tournament_resumes_from_another_folder_and_replays_from_a_third(run_folder, monkeypatch) -> None:
    first = tournament("ql@run/ql.ckpt,tracker", "run/t.db")
    assert "tournament 1 in run/t.db: 2 matches" in first
    with ResultStore(run_folder / "t.db", readonly=True) as store:
        assert store.tournament().config.players == ("ql@ql.ckpt", "tracker")
    monkeypatch.chdir(run_folder)
    again = tournament("ql@ql.ckpt,tracker", "t.db")
    assert "resuming tournament 1 in t.db: 2 of 2 matches already played" in again
    (run_folder.parent / "elsewhere").mkdir()
    monkeypatch.chdir(run_folder.parent / "elsewhere")
    replayed = runner.invoke(app, ["replay", "../run/t.db", "1/1"])
    assert replayed.exit_code == 0, replayed.output
    assert "the same game" in replayed.output


def test_a_checkpoint_changed_in_place_is_another_tournament_and_the_old_one_no_longer_replays(run_folder) -> None:
    tournament("ql@run/ql.ckpt,tracker", "run/t.db")
    registry.create("ql@fresh").save(run_folder / "ql.ckpt")  # retrained in place: another player, same path
    with pytest.warns(UserWarning) as warned:
        again = tournament("ql@run/ql.ckpt,tracker", "run/t.db")
    assert "tournament 2 in run/t.db: 2 matches" in again
    said = "the checkpoint of ql@ql.ckpt changed since tournament 1 was played: this is another tournament beside it"
    assert [str(warning.message) for warning in warned] == [said]
    with ResultStore(run_folder / "t.db", readonly=True) as store:
        first, second = store.tournaments()
        assert first.config.checkpoints != second.config.checkpoints
        assert len(store.matches(first.id)) == len(store.matches(second.id)) == 2
    replayed = runner.invoke(app, ["replay", "run/t.db", "1/1", "--tournament", "1"])
    assert replayed.exit_code == 2
    assert replayed.output.strip().splitlines() == [
        "error: the checkpoint of ql@ql.ckpt is not the one tournament 1 was played with: its content changed since"
    ]


def test_another_shipped_checkpoint_is_another_tournament(tmp_path, monkeypatch) -> None:
    """The bug of the issue: ``dqn`` (or ``ql``) plays the shipped checkpoint, and a tournament of it resumed
    after that file changed would have mixed two players' games under one name."""
    assert SHIPPED_QL is not None
    shipped = tmp_path / "pong_ql.ckpt"
    shutil.copyfile(SHIPPED_QL, shipped)
    monkeypatch.setattr(registry, "_shipped", lambda found, agent: shipped)
    config = TournamentConfig(("ql", "tracker"), 1, 0, 1, 1000, False)
    before = in_results_file(config, tmp_path / "t.db")
    registry.create("ql@fresh").save(shipped)
    after = in_results_file(config, tmp_path / "t.db")
    assert before.players == after.players == ("ql", "tracker")
    assert before.digest() != after.digest()
    no_checkpoints = TournamentConfig(("mpc", "tracker"), 1, 0, 1, 1000, False)
    assert in_results_file(no_checkpoints, tmp_path / "t.db") == no_checkpoints  # its digest as it was
