"""The one trainer (``arena train``) for every learning player: tabular and DQN, budgets in episodes or
steps, greedy evaluations with the best learner kept, outputs and a rerun of the same command."""

from __future__ import annotations

import csv
import json

import pytest
import torch

from agents import registry
from arena.cli.app import app
from tests.helpers import runner
from tournaments.competitions.training.config import TrainingError, training_config
from tournaments.competitions.training.loop import train
from tournaments.play.rules import ConfigError, GameRules
from tournaments.results.configs import TrainingConfig
from tournaments.results.store import ResultStore

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses

SMALL_DQN = "dqn(learning_starts=100,batch_size=32,buffer_size=2000,train_every=1,eps_steps=1000)"


def test_a_step_budget_ends_with_the_game_that_crosses_it_and_evaluates_on_a_grid(tmp_path):
    config = training_config(SMALL_DQN, "cpu", episodes=None, steps=300, seed=3, rules=GameRules(2), eval_every=150)
    with ResultStore(tmp_path / "run.db") as store:
        run = train(config, store)
        stored = store.curve(store.trainings()[0])
    trained = [p for p in run.curve if p.kind == "train"]
    assert run.steps >= 300 and trained[-2].step < 300 <= trained[-1].step
    evaluations = run.evaluations
    assert evaluations and all(p.step >= 150 for p in evaluations) and evaluations[-1].step == run.steps
    assert [p.step // 150 for p in evaluations] == sorted({p.step // 150 for p in evaluations})
    assert run.best is not None and stored == run.curve
    learner = run.learner
    assert learner.core.steps == run.steps and len(learner.core.buffer) == run.steps  # it learned from every step
    assert learner.core.updates > 0


def test_the_same_seed_gives_the_same_dqn_run():
    config = training_config(SMALL_DQN, "cpu", episodes=2, steps=None, seed=5, rules=GameRules(1))
    first, second = train(config), train(config)
    assert [(p.game_reward, p.steps) for p in first.curve] == [(p.game_reward, p.steps) for p in second.curve]
    networks = (run.learner.core.network.state_dict().values() for run in (first, second))
    assert all(torch.equal(a, b) for a, b in zip(*networks, strict=True))


@pytest.mark.parametrize(
    ("learner", "opponent", "episodes", "steps", "message"),
    [
        ("tracker", "cpu", 1, None, "does not learn"),
        ("cpu", "tracker", 1, None, "does not learn"),
        ("mprl", "cpu", 1, 100, "one budget"),
        ("mprl", "cpu", None, 0, "--steps must be at least 1"),
        ("mprl", "nosuch", 1, None, "unknown pong agent"),
    ],
)
def test_a_bad_training_config_is_refused_before_anything_runs(learner, opponent, episodes, steps, message):
    with pytest.raises((TrainingError, registry.UnknownAgentError), match=message):
        training_config(learner, opponent, episodes, steps, seed=0)


def test_evaluations_of_no_games_are_refused_and_no_games_without_evaluations_are_not():
    with pytest.raises(TrainingError, match="--eval-games must be at least 1 when there are evaluations, got 0"):
        training_config("ql", "cpu", episodes=1, steps=None, seed=0, eval_every=100, eval_games=0)
    with pytest.raises(ConfigError, match="eval_games must be at least 1 when there are evaluations"):
        TrainingConfig("ql", "cpu", 1, None, 0, GameRules(1, 200, timing="simultaneous"), eval_every=100, eval_games=0)
    assert training_config("ql", "cpu", episodes=1, steps=None, seed=0, eval_games=0).eval_games == 0


@pytest.mark.parametrize(
    ("options", "message"),
    [
        (["--points", "0"], "--points must be at least 1, got 0"),
        (["--max-steps", "0"], "--max-steps must be at least 1, got 0"),
        (["--envs", "0"], "--envs must be at least 1, got 0"),
        (["--eval-games", "10001"], "--eval-games must be from 0 (no evaluation) to 10000, got 10001"),
        (["--eval-every", "-1"], "--eval-every must be 0 (no evaluation) or more, got -1"),
        (["--eval-every", "10", "--eval-games", "0"], "--eval-games must be at least 1 when there are evaluations"),
        (["--episodes", "1", "--steps", "10"], "one budget, episodes or steps"),
    ],
)
def test_the_config_checks_every_training_option_and_names_it(tmp_path, options, message):
    out = tmp_path / "new"
    result = runner.invoke(app, ["train", "ql", *options, "--out", str(out)])
    assert result.exit_code == 2 and message in result.output and "Traceback" not in result.output
    assert not out.exists()


def test_arena_train_dqn_goes_through_the_same_trainer_and_writes_the_same_outputs(tmp_path):
    out = tmp_path / "run"
    args = ["train", SMALL_DQN, "--vs", "cpu", "--steps", "150", "--points", "1", "--eval-every", "100"]
    result = runner.invoke(app, [*args, "--eval-games", "1", "--out", str(out)])
    assert result.exit_code == 0, result.output
    for name in ("agent.ckpt", "best.ckpt", "curve.csv", "curve.png", "agent.json", "results.sqlite"):
        assert (out / name).is_file(), name
    assert (out / "curve.png").read_bytes()[:4] == b"\x89PNG"
    metadata = json.loads((out / "agent.json").read_text())
    assert metadata["training"]["steps"] == 150 and metadata["steps"] >= 150 and metadata["command"]
    assert metadata["arena_version"] and -1 <= metadata["best_eval_lower_bound"] <= 1
    with open(out / "curve.csv") as file:
        kinds = [row["kind"] for row in csv.DictReader(file)]
    assert "train" in kinds and "eval" in kinds
    registry.create(f"dqn@{out / 'best.ckpt'}")
    again = runner.invoke(app, [*args, "--eval-games", "1", "--out", str(out)])  # finished: read back
    assert again.exit_code == 0, again.output
    assert "already stored" in again.output
    other = runner.invoke(app, [*args, "--eval-games", "2", "--out", str(out)])
    assert other.exit_code == 2 and "holds another training run (eval_games 2 here, 1 there)" in other.output
