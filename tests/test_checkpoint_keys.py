"""A stored run (a tournament, a training run, a pendulum league) means its players: the checkpoint paths
of its specs are stored relative to the results file, so the same command resumes it from another folder
and ``arena replay`` finds them from any folder, and each checkpoint's content digest is part of its key,
so a checkpoint that changed (a player retrained in place, another shipped checkpoint) is another run,
never more games of the old one."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from click.testing import Result
from typer.testing import CliRunner

from agents import registry
from agents.shipped import shipped_checkpoint
from arena.cli.app import app
from tournaments.competitions.checkpoints import checkpoint_digest, in_results_file
from tournaments.competitions.training.config import training_config
from tournaments.competitions.training.loop import train as train_run
from tournaments.play.rules import GameRules
from tournaments.results.configs import TournamentConfig
from tournaments.results.store import ResultStore, league_key

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses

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
    config = TournamentConfig(("ql", "tracker"), 1, 0, GameRules(1, 1000), False)
    before = in_results_file(config, tmp_path / "t.db")
    registry.create("ql@fresh").save(shipped)
    after = in_results_file(config, tmp_path / "t.db")
    assert before.players == after.players == ("ql", "tracker")
    assert before.digest() != after.digest()
    no_checkpoints = TournamentConfig(("mpc", "tracker"), 1, 0, GameRules(1, 1000), False)
    assert in_results_file(no_checkpoints, tmp_path / "t.db") == no_checkpoints  # its digest as it was


def train(learner: str, vs: str, out: str, *more: str) -> Result:
    result = runner.invoke(app, ["train", learner, "--vs", vs, "--episodes", "2", "--points", "1", "--out", out, *more])
    assert result.exit_code == 0, result.output
    return result


def test_a_training_run_resumes_from_another_folder_and_by_resume_from_a_third(run_folder, monkeypatch) -> None:
    first = train("ql@run/ql.ckpt", "tracker,ql@run/ql.ckpt", "run/out")
    assert "load with ql@run/out/agent.ckpt" in first.output
    with ResultStore(run_folder / "out" / "results.sqlite", readonly=True) as store:
        (stored,) = store.trainings()
    assert (stored.config.learner, stored.config.opponent) == ("ql@../ql.ckpt", "tracker,ql@../ql.ckpt")
    assert stored.config.checkpoint_of == {"ql@../ql.ckpt": checkpoint_digest("ql@run/ql.ckpt"), "tracker": ""}
    monkeypatch.chdir(run_folder)
    again = train("ql@ql.ckpt", "tracker,ql@ql.ckpt", "out")
    assert "resuming: 2 episodes" in again.output
    (run_folder.parent / "elsewhere").mkdir()
    monkeypatch.chdir(run_folder.parent / "elsewhere")
    resumed = runner.invoke(app, ["train", "--resume", "--out", "../run/out"])
    assert resumed.exit_code == 0, resumed.output
    assert "resuming: 2 episodes" in resumed.output
    with ResultStore(run_folder / "out" / "results.sqlite", readonly=True) as store:
        assert [run.id for run in store.trainings()] == [stored.id]


def test_a_checkpoint_changed_in_place_is_another_training_run(run_folder, tmp_path) -> None:
    """``arena train``'s OUT holds one run: the same command after its learner's checkpoint changed is
    another run, refused there in one line; a results file of many runs (``arena tournament --train``'s)
    holds it beside the old one, with one warning."""
    train("ql@run/ql.ckpt", "tracker", "run/out")
    registry.create("ql@fresh").save(run_folder / "ql.ckpt")  # retrained in place: another player, same path
    refused = runner.invoke(app, ["train", "ql@run/ql.ckpt", "--vs", "tracker", "--episodes", "2", "--points", "1",
                                  "--out", "run/out"])  # fmt: skip
    assert refused.exit_code == 2
    assert refused.output.strip().splitlines() == [
        "error: the checkpoint of ql@../ql.ckpt changed since the training run in run/out was trained: this is "
        "another training run; choose a new --out directory"
    ]
    config = training_config("ql@run/ql.ckpt", "tracker", 1, None, 0, GameRules(1))
    with ResultStore(tmp_path / "t.db") as store:
        trained = train_run(config, store)
        shutil.copyfile(SHIPPED_QL, run_folder / "ql.ckpt")
        with pytest.warns(UserWarning) as warned:
            retrained = train_run(config, store)
        first, second = store.trainings()
    said = "the checkpoint of ql@run/ql.ckpt changed since training 1 was played: this is another training beside it"
    assert [str(warning.message) for warning in warned] == [said]
    assert (trained.training.id, retrained.training.id) == (first.id, second.id)
    assert first.config.checkpoints != second.config.checkpoints


def pendulum(agents: str, db: str) -> str:
    args = ["pendulum", "--agents", agents, "--episodes", "1", "--seeds", "1", "--max-steps", "50", "--db", db]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    return result.output


@pytest.fixture
def pendulum_folder(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """tmp_path/run holding an untrained pendulum Q-learner's checkpoint, the working folder tmp_path."""
    (tmp_path / "run").mkdir()
    registry.create("ql@fresh", world="pendulum").save(tmp_path / "run" / "ql.ckpt")
    monkeypatch.chdir(tmp_path)
    return tmp_path / "run"


def test_the_same_league_resumes_from_another_folder(pendulum_folder, monkeypatch) -> None:
    assert "league 1 stored in run/l.db" in pendulum("ql@run/ql.ckpt,mpc", "run/l.db")
    with ResultStore(pendulum_folder / "l.db", readonly=True) as store:
        (league,) = store.leagues()
        assert league.config.agents == ("ql@ql.ckpt", "mpc")
    monkeypatch.chdir(pendulum_folder)
    again = pendulum("ql@ql.ckpt,mpc", "l.db")
    assert "resuming the league in l.db: 2 of 2 episodes already played" in again
    assert "league 1 stored in l.db" in again


def test_a_checkpoint_changed_in_place_is_another_league(pendulum_folder) -> None:
    pendulum("ql@run/ql.ckpt,mpc", "run/l.db")
    with ResultStore(pendulum_folder / "l.db", readonly=True) as store:
        (league,) = store.leagues()
        learned = store.checkpoint(league.owner, league_key("ql@ql.ckpt", 0))
    assert learned is not None
    (pendulum_folder / "ql.ckpt").write_bytes(learned)  # the player after its episode: another player, same path
    with pytest.warns(UserWarning) as warned:
        again = pendulum("ql@run/ql.ckpt,mpc", "run/l.db")
    assert "league 2 stored in run/l.db" in again
    said = "the checkpoint of ql@ql.ckpt changed since league 1 was played: this is another league beside it"
    assert [str(warning.message) for warning in warned] == [said]


def experiment(opponent: str, out: str) -> Result:
    args = ["experiment", "fig3", "--only", "ql", "--vs", opponent, "--episodes", "1", "--seeds", "1", "--points", "1",
            "--workers", "1", "--out", out]  # fmt: skip
    return runner.invoke(app, args)


def test_an_experiment_against_a_checkpoint_resumes_from_another_folder_and_refuses_it_changed(
    run_folder, monkeypatch
) -> None:
    assert experiment("ql@run/ql.ckpt", "run/exp").exit_code == 0
    monkeypatch.chdir(run_folder)
    again = experiment("ql@ql.ckpt", "exp")
    assert again.exit_code == 0, again.output
    assert "1 of 1 runs were read back from exp/experiment.sqlite" in again.output
    registry.create("ql@fresh").save(run_folder / "ql.ckpt")
    refused = experiment("ql@ql.ckpt", "exp")
    assert refused.exit_code == 2
    assert refused.output.strip().splitlines() == [
        "error: the checkpoint of ql@../ql.ckpt changed since the experiment in exp was played: this is another "
        "experiment; choose a new --out"
    ]
