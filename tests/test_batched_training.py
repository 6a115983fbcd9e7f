"""Batched acting (``arena train --envs N``): a DQN acting in several games at once plays exactly the games it
would play one at a time, learns at the same update-to-data ratio, and the trainer's curve, store, resume and
command line work as with one game at a time, with the envs in this process or in a worker process."""

from __future__ import annotations

import itertools
import multiprocessing

import pytest
import torch

from arena.cli.app import app
from tests.helpers import runner
from tournaments.competitions.training.config import TrainingError, training_config
from tournaments.competitions.training.loop import TrainingRun, train
from tournaments.play.rules import GameRules
from tournaments.results.configs import TrainingConfig
from tournaments.results.store import ResultStore

# ε = 0 and no update within the run (learning_starts past what the buffer can hold): every game is played
# greedily by the same network, the shipped one
FROZEN = "dqn(eps_start=0,eps_end=0,learning_starts=100000000,batch_size=32,buffer_size=5000)"
SMALL = "dqn(learning_starts=100,batch_size=32,buffer_size=4000,eps_steps=1000)"


pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("one_torch_thread")]


def _transitions(run: TrainingRun) -> tuple[torch.Tensor, torch.Tensor]:
    """The learner's replay buffer as a multiset of rows (the distinct rows and their counts): the same
    transitions in whatever order the games interleaved them."""
    data = run.learner.core.buffer[:]
    columns = [
        data["observation"].flatten(1), data["action"][:, None].float(), data["next", "observation"].flatten(1),
        data["next", "reward"], data["next", "terminated"].float(), data["next", "done"].float(),
    ]  # fmt: skip
    rows, counts = torch.unique(torch.cat(columns, dim=1), dim=0, return_counts=True)
    return rows, counts


@pytest.mark.parametrize("opponent", ["cpu", "tracker"])
def test_a_batch_of_games_plays_the_games_one_at_a_time_would(opponent):
    """Same seeds, same fixed greedy policy: the same games (points, steps) and the very same transitions
    (each game with its own frame stack), whether the games run one after another or three at once."""
    runs = [
        train(training_config(FROZEN, opponent, episodes=5, steps=None, seed=4, rules=GameRules(1), envs=envs))
        for envs in (1, 3)
    ]
    one, batched = ([(p.game_reward, p.steps) for p in run.curve] for run in runs)
    assert sorted(one) == sorted(batched) and len(one) == 5
    assert runs[0].steps == runs[1].steps == runs[1].learner.core.steps
    for a, b in zip(_transitions(runs[0]), _transitions(runs[1]), strict=True):
        assert torch.equal(a, b)


def _games(run: TrainingRun, kind: str) -> list[tuple[str, str, float, float, int]]:
    """The run's games of ``kind`` as a multiset: opponent, seat, game reward, points, steps."""
    return sorted((p.opponent, p.side, p.game_reward, p.points, p.steps) for p in run.curve if p.kind == kind)


@pytest.mark.parametrize("pool", ["cpu", "tracker,mpc", "cpu,tracker"])
def test_a_batch_of_league_games_plays_the_games_one_at_a_time_would(pool):
    """A pool in turn from both seats, from random openings: each game's opponent, seat, opening and seeds are
    its index's, so a frozen greedy learner plays the same training games three at once as one by one, and
    the evaluation at the end (from both seats against each player) the same games too. A pool with the Atari
    CPU and a player plays both kinds of game side by side in one batch."""
    rules = GameRules(1, openings="random:4")
    runs = [
        train(training_config(FROZEN, pool, episodes=6, steps=None, seed=3, rules=rules, eval_every=10**6,
                              eval_games=4, envs=envs, sides="both"))
        for envs in (1, 3)
    ]  # fmt: skip
    one, batched = runs
    assert _games(batched, "train") == _games(one, "train")
    assert _games(batched, "eval") == _games(one, "eval")
    seats = {(p.opponent, p.side) for p in one.curve if p.kind == "train"}
    assert seats == {(opponent, side) for opponent in pool.split(",") for side in ("right", "left")
                     if side == "right" or opponent != "cpu"}  # fmt: skip
    assert {(p.opponent, p.side) for p in one.evaluations} == {
        (opponent, "right" if opponent == "cpu" else "both") for opponent in pool.split(",")
    }


def _killed_and_resumed(config: TrainingConfig, store: ResultStore, after: int) -> TrainingRun:
    """The run killed (a Ctrl-C) as its ``after``-th game is stored, then rerun: what the rerun returns. In
    between, the store holds those games and no env worker is left."""

    def kill(point):
        if point.episode == after:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        train(config, store, on_point=kill)
    assert len(store.curve(store.trainings()[0])) == after
    assert multiprocessing.active_children() == []  # the env worker ended with the killed run
    return train(config, store)


def test_a_batched_league_draws_from_its_population_and_resumes_from_its_last_stored_game(tmp_path):
    """pfsp over a fixed player and the learner's snapshots, from both seats, with the envs in a worker: the
    snapshots join the pool as they are taken, the learner learns from both seats, and a killed run goes on
    from its last stored game to the end of its budget."""
    config = training_config(SMALL, "tracker,self", episodes=26, steps=None, seed=5, rules=GameRules(1),
                             envs=4, sides="both", sampling="pfsp", env_process=True)  # fmt: skip
    with ResultStore(tmp_path / "run.db") as store:
        run = _killed_and_resumed(config, store, after=23)
        stored = store.curve(store.trainings()[0])
    assert stored == run.curve and [p.episode for p in run.curve] == list(range(1, 27))
    assert {p.opponent for p in run.curve} == {"tracker", "self:0", "self:20"}
    assert {p.side for p in run.curve} == {"right", "left"}
    assert all(a.step < b.step for a, b in itertools.pairwise(run.curve))  # resumed at the stored step count
    assert run.learner.core.updates > 0 and multiprocessing.active_children() == []


@pytest.mark.parametrize("env_process", [False, True])
def test_batched_training_curve_is_one_point_per_game_in_order_with_the_same_update_ratio(tmp_path, env_process):
    """In this process or with the envs in a worker (two halves taking turns): the same bookkeeping."""
    config = training_config(
        SMALL,
        "cpu",
        None,
        500,
        seed=2,
        rules=GameRules(1),
        eval_every=200,
        eval_games=2,
        envs=4,
        env_process=env_process,
    )
    with ResultStore(tmp_path / "run.db") as store:
        run = train(config, store)
        stored = store.curve(store.trainings()[0])
    assert stored == run.curve
    trained = [p for p in run.curve if p.kind == "train"]
    assert [p.episode for p in trained] == list(range(1, len(trained) + 1))
    assert all(a.step <= b.step for a, b in itertools.pairwise(trained))
    assert trained[-1].step == run.steps == run.learner.core.steps == len(run.learner.core.buffer)  # every step learned
    assert sum(p.steps for p in trained) == run.steps  # every game that started ended, and is on the curve
    assert trained[-5].step < 500 <= trained[-4].step  # no game starts once the budget is spent
    evaluations = run.evaluations
    assert evaluations[-1].step == run.steps  # the run ends with one, after the game that ended it
    marks = [p.step // 200 for p in evaluations[:-1]]  # before it, one at the game that crosses each mark
    assert marks == sorted(set(marks)) and all(mark >= 1 for mark in marks)
    # one update of batch_size every train_every (4) env steps from learning_starts on, as one game at a time
    assert run.learner.core.updates == len(range(100, run.steps + 1, 4))
    assert run.best is not None and run.train_s > 0
    assert multiprocessing.active_children() == []  # the env worker ended with the run


@pytest.mark.parametrize("env_process", [False, True])
def test_a_killed_batched_run_resumes_from_its_last_stored_game(tmp_path, env_process):
    config = training_config(
        SMALL, "cpu", episodes=6, steps=None, seed=1, rules=GameRules(1), envs=2, env_process=env_process
    )
    with ResultStore(tmp_path / "run.db") as store:
        run = _killed_and_resumed(config, store, after=3)
    assert [p.episode for p in run.curve] == [1, 2, 3, 4, 5, 6]
    assert run.learner.core.steps == run.steps  # the stored checkpoint's steps, then the games after the resume


def test_envs_and_env_process_are_each_another_run_and_read_back_as_given():
    config = training_config("dqn", "cpu", episodes=2, steps=None, seed=0)
    batched = training_config("dqn", "cpu", episodes=2, steps=None, seed=0, envs=4)
    worker = training_config("dqn", "cpu", episodes=2, steps=None, seed=0, envs=4, env_process=True)
    assert (config.envs, config.env_process, batched.env_process) == (1, False, False)
    assert len({config.digest(), batched.digest(), worker.digest()}) == 3
    assert all(TrainingConfig.from_dict(run.to_dict()) == run for run in (config, batched, worker))
    with pytest.raises(TrainingError, match="give --envs above 1"):
        training_config("dqn", "cpu", episodes=2, steps=None, seed=0, env_process=True)


@pytest.mark.parametrize(
    ("learner", "opponent", "envs", "message"),
    [("mprl", "cpu", 4, "plays one game at a time"), ("dqn", "ql", 4, "learns"), ("dqn", "cpu", 0, "--envs must be")],
)
def test_envs_above_one_needs_a_batch_learner_and_a_fixed_opponent(learner, opponent, envs, message):
    with pytest.raises(TrainingError, match=message):
        training_config(learner, opponent, 1, None, seed=0, envs=envs)


def test_arena_train_dqn_with_envs_runs_end_to_end(tmp_path):
    out = tmp_path / "run"
    args = ["train", "dqn", "--vs", "cpu", "--envs", "4", "--steps", "600", "--points", "1", "--out", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    for name in ("agent.ckpt", "curve.csv", "curve.png", "agent.json", "results.sqlite"):
        assert (out / name).is_file(), name
    with ResultStore(out / "results.sqlite", readonly=True) as store:
        (training,) = store.trainings()
        assert training.config.envs == 4 and training.config.env_process is False and len(store.curve(training)) >= 4
    again = runner.invoke(app, args)
    assert again.exit_code == 0 and "already stored" in again.output
    refused = runner.invoke(app, ["train", "mprl", "--vs", "cpu", "--envs", "2", "--out", str(tmp_path / "mprl")])
    assert refused.exit_code == 2 and "one game at a time" in refused.output
    worker = runner.invoke(app, [*args[:-1], str(tmp_path / "worker"), "--env-process"])
    assert worker.exit_code == 0, worker.output
    with ResultStore(tmp_path / "worker" / "results.sqlite", readonly=True) as store:
        assert store.trainings()[0].config.env_process is True
