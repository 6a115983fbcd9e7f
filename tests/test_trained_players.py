"""Trained players: a learner trained against a pool of opponents from both sides, `arena tournament
--train N` (stored, reused on a rerun, resumed after a SIGKILL), `arena train --resume` and `--save-every`,
and the shipped checkpoints with their metadata."""

from __future__ import annotations

import json
import subprocess
from collections import Counter
from dataclasses import replace

import pytest

from agents import registry
from agents.shipped import SHIPPED, shipped, shipped_checkpoint, shipped_metadata
from arena.cli.app import app
from tests.helpers import ARENA, arena_environment, count_rows, kill_once_stored, runner
from tournaments.competitions.checkpoints import in_results_file
from tournaments.competitions.entrants import checkpoint_path, entrant_training, train_entrants
from tournaments.competitions.training.config import SELF, TrainingError, training_config
from tournaments.competitions.training.evaluation import best_evaluation, evaluation_evidence
from tournaments.competitions.training.loop import train
from tournaments.competitions.training.pool import (
    PFSP_WINDOW,
    SNAPSHOT_GAMES,
    Fixture,
    pfsp_opponents,
    pfsp_weights,
    snapshot_keys,
)
from tournaments.play.rules import GameRules
from tournaments.results.records import CurvePoint
from tournaments.results.store import ResultStore

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses

POOL = "cpu,tracker,random,self"


def test_a_pool_gives_each_game_its_opponent_and_side_in_turn():
    config = training_config("ql", POOL, episodes=8, steps=None, seed=0, sides="both")
    fixtures = [Fixture.of(config, index) for index in range(8)]
    assert [f.opponent for f in fixtures] == ["cpu", "tracker", "random", SELF] * 2
    # the CPU only plays the left paddle; every other opponent is met from the left in odd rounds
    assert [f.side for f in fixtures] == ["right"] * 4 + ["right", "left", "left", "left"]
    right_only = training_config("ql", POOL, episodes=8, steps=None, seed=0)
    assert {Fixture.of(right_only, index).side for index in range(8)} == {"right"}


def test_pool_training_stores_each_point_with_its_opponent_and_side_and_evaluates_each_opponent(tmp_path):
    config = training_config(
        "ql", POOL, episodes=8, steps=None, seed=0, rules=GameRules(1, 400), eval_every=1, eval_games=2,
        sides="both",
    )  # fmt: skip
    with ResultStore(tmp_path / "run.db") as store:
        run = train(config, store)
        stored = store.curve(store.trainings()[-1])
    trained = [point for point in run.curve if point.kind == "train"]
    assert [(p.opponent, p.side) for p in trained] == [(Fixture.of(config, i).opponent, Fixture.of(config, i).side)
                                                        for i in range(8)]  # fmt: skip
    evaluations = [point for point in run.curve if point.kind == "eval"]
    assert {p.opponent for p in evaluations} == {"cpu", "tracker", "random"}  # not the moving snapshot
    assert {p.side for p in evaluations if p.opponent != "cpu"} == {"both"}
    assert stored == run.curve  # opponent and side survive the store


def test_the_self_snapshot_is_the_learner_as_it_was_every_snapshot_games():
    config = training_config("ql", "self", episodes=SNAPSHOT_GAMES + 1, steps=None, seed=0, rules=GameRules(1, 300))
    run = train(config)
    assert run.episodes == SNAPSHOT_GAMES + 1 and all(p.opponent == SELF for p in run.curve)


def test_a_pool_refuses_an_unknown_player_and_a_batch_keeps_the_cpu():
    with pytest.raises(Exception, match="unknown pong agent 'trakcer'"):
        training_config("ql", "cpu,trakcer", episodes=2, steps=None, seed=0)
    assert training_config("dqn@fresh", "cpu,tracker", episodes=2, steps=None, seed=0, envs=2).pool == (
        "cpu",
        "tracker",
    )


def test_train_entrants_trains_each_learner_once_and_a_rerun_reuses_it(tmp_path):
    db = tmp_path / "arena-results.sqlite"
    players = ("mprl", "mpc", "ql")
    trained = train_entrants(db, players, 2, "pool", 0, GameRules(1, 400))
    assert trained[1] == "mpc" and [spec.split("@")[0] for spec in trained] == list(players)
    for player, spec in zip(players, trained, strict=True):
        if player != "mpc":
            config = in_results_file(entrant_training(player, players, 2, "pool", 0, GameRules(1, 400)), db)
            assert spec == f"{player}@{checkpoint_path(db, config)}" and checkpoint_path(db, config).is_file()
            registry.create(spec)
    points = count_rows(db, "curve_point")
    assert (
        train_entrants(db, players, 2, "pool", 0, GameRules(1, 400)) == trained
        and count_rows(db, "curve_point") == points
    )


def test_tournament_train_resumes_its_training_after_a_sigkill(tmp_path):
    args = ["tournament", "--agents", "ql,tracker", "--train", "6", "--points", "2", "--games", "1", "--workers", "1"]
    db = tmp_path / "arena-results.sqlite"
    survived = kill_once_stored([*ARENA, *args], tmp_path, db, "curve_point")
    assert 1 <= survived < 6, "the kill did not land mid-training"
    with ResultStore(db, readonly=True) as store:
        before = store.curve(store.trainings()[-1])
    rerun = subprocess.run([*ARENA, *args], cwd=tmp_path, env=arena_environment(), capture_output=True, text=True)
    assert rerun.returncode == 0, rerun.stderr
    assert f"going on from episode {len(before)}" in rerun.stdout
    with ResultStore(db, readonly=True) as store:
        (training,) = store.trainings()
        after = store.curve(training)
    assert after[: len(before)] == before and len(after) == 6  # kept, then continued: not from zero
    reference = train(training.config)
    assert [(p.game_reward, p.steps) for p in after] == [(p.game_reward, p.steps) for p in reference.curve]


def test_train_resume_goes_on_with_the_stored_run_and_save_every_writes_as_it_goes(tmp_path):
    out = tmp_path / "run"
    args = ["train", "ql", "--vs", "tracker", "--episodes", "4", "--points", "1", "--save-every", "2"]
    first = runner.invoke(app, [*args, "--out", str(out)])
    assert first.exit_code == 0, first.output
    assert json.loads((out / "agent.json").read_text())["episodes"] == 4
    resumed = runner.invoke(app, ["train", "--resume", "--out", str(out)])
    assert resumed.exit_code == 0 and "resuming: 4 episodes" in resumed.output
    nothing = runner.invoke(app, ["train", "--resume", "--out", str(tmp_path / "none")])
    assert nothing.exit_code == 2 and "nothing to resume" in nothing.output
    both = runner.invoke(app, ["train", "ql", "--resume", "--out", str(out)])
    assert both.exit_code == 2 and "give no AGENT" in both.output


def test_save_every_writes_the_checkpoint_before_the_run_ends(tmp_path):
    out = tmp_path / "run"
    command = [*ARENA, "train", "ql", "--vs", "tracker", "--episodes", "50", "--points", "3", "--save-every", "1",
               "--out", str(out)]  # fmt: skip
    kill_once_stored(command, tmp_path, out / "results.sqlite", "curve_point")
    # killed as soon as the first game was stored: its checkpoint may or may not be out yet, but any file
    # that is there is whole
    if (out / "agent.ckpt").exists():
        registry.create(f"ql@{out / 'agent.ckpt'}")


@pytest.mark.parametrize("key", shipped(), ids="-".join)
def test_every_shipped_checkpoint_loads_and_has_its_metadata(key):
    world, name, variant = key
    path = shipped_checkpoint(world, name, variant)
    assert path is not None and path.is_file(), f"{SHIPPED[key]} is missing"
    metadata = shipped_metadata(world, name, variant)
    assert metadata is not None and metadata["arena_version"]
    assert "training" in metadata or "league" in metadata  # the run's config: seeds, opponents, budget
    for field in ("episodes", "steps", "train_s", "evaluation"):
        assert field in metadata, field
    assert metadata.get("regenerate") or metadata.get("command")
    agent = registry.create(name, world=world)  # the bare name plays it
    assert agent.pretrained
    fresh = registry.create(f"{name}@fresh", world=world)
    assert not fresh.pretrained


def test_train_writes_a_curve_tensorboard_reads(tmp_path):
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    board = tmp_path / "tb"
    args = ["train", "ql", "--vs", "tracker", "--episodes", "3", "--points", "1", "--eval-every", "1"]
    result = runner.invoke(app, [*args, "--tensorboard", str(board), "--out", str(tmp_path / "run")])
    assert result.exit_code == 0, result.output
    events = EventAccumulator(str(board))
    events.Reload()
    tags = events.Tags()["scalars"]
    assert {"train/game_reward", "eval/tracker", "train/q_states"} <= set(tags)
    with ResultStore(tmp_path / "run" / "results.sqlite", readonly=True) as store:
        curve = store.curve(store.trainings()[-1])
    trained = [point for point in curve if point.kind == "train"]
    assert [(e.step, e.value) for e in events.Scalars("train/game_reward")] == [
        (p.step, p.game_reward) for p in trained
    ]


def test_two_spellings_of_one_training_run_are_one_run():
    one = training_config("mprl(h_y=5.0)", "tracker( deadzone=3.0 ),cpu", episodes=2, steps=None, seed=0)
    other = training_config("mprl", "tracker(deadzone=3),cpu", episodes=2, steps=None, seed=0)
    assert one == other and one.digest() == other.digest() and one.pool == ("tracker(deadzone=3)", "cpu")


def _lost(opponent: str, share: float) -> CurvePoint:
    """A training game against ``opponent`` in which the learner won ``share`` of 10 points."""
    return CurvePoint("train", 1, 1, 0.0, 10 * share, 10 * (1 - share), 1, False, 0.0, {}, opponent, "right")


def test_pfsp_draws_the_opponents_the_learner_loses_to_most_and_keeps_the_others_in_play():
    config = training_config("ql", "cpu,tracker,random", episodes=8, steps=None, seed=0, sampling="pfsp")
    curve = [_lost("tracker", 0.1)] * PFSP_WINDOW + [_lost("cpu", 1.0)] * PFSP_WINDOW
    weights = dict(zip(["cpu", "tracker", "random"], pfsp_weights(["cpu", "tracker", "random"], curve), strict=True))
    assert weights["tracker"] > weights["random"] > weights["cpu"] > 0  # unplayed random counts as an even game
    drawn = Counter(Fixture.of(config, index, curve).opponent for index in range(400))
    assert drawn["tracker"] > drawn["random"] > drawn["cpu"] > 0
    assert [Fixture.of(config, i, curve) for i in range(20)] == [Fixture.of(config, i, curve) for i in range(20)]


def test_pfsp_plays_a_population_of_the_learners_last_snapshots_from_both_seats():
    assert snapshot_keys(0) == ["self:0"] and snapshot_keys(SNAPSHOT_GAMES - 1) == ["self:0"]
    assert snapshot_keys(10 * SNAPSHOT_GAMES) == [f"self:{g * SNAPSHOT_GAMES}" for g in range(7, 11)]
    config = training_config("ql", "tracker,self", episodes=8, steps=None, seed=0, sides="both", sampling="pfsp")
    assert pfsp_opponents(config, 3 * SNAPSHOT_GAMES) == ["tracker", *snapshot_keys(3 * SNAPSHOT_GAMES)]
    fixtures = [Fixture.of(config, index) for index in range(40)]
    assert {f.side for f in fixtures[1::2]} == {"left"} and {f.side for f in fixtures[::2]} == {"right"}


def test_a_pfsp_run_stopped_and_resumed_plays_the_games_of_one_uninterrupted_run(tmp_path):
    config = training_config(
        "ql", "tracker,self", episodes=SNAPSHOT_GAMES + 4, steps=None, seed=3, rules=GameRules(1, 300),
        sides="both", sampling="pfsp", eval_every=2000, eval_games=2,
    )  # fmt: skip
    with ResultStore(tmp_path / "whole.db") as store:
        whole = train(config, store).curve
        snapshots = [store.checkpoint(store.trainings()[-1].owner, key) for key in ("self:0", "self:20")]

    class Stop(Exception):
        pass

    def stop_after(point: CurvePoint) -> None:
        if point.kind == "train" and point.episode == SNAPSHOT_GAMES + 2:
            raise Stop

    with ResultStore(tmp_path / "resumed.db") as store:
        with pytest.raises(Stop):
            train(config, store, on_point=stop_after)
        resumed = train(config, store).curve
        restored = [store.checkpoint(store.trainings()[-1].owner, key) for key in ("self:0", "self:20")]
    assert [replace(p, wall_s=0.0) for p in resumed] == [replace(p, wall_s=0.0) for p in whole]
    assert restored == snapshots and None not in snapshots and snapshots[0] != snapshots[1]


def test_the_best_learner_is_chosen_by_the_lower_bound_of_its_evaluation_not_its_mean():
    def evaluation(step: int, mean: float, sd: float) -> CurvePoint:
        return CurvePoint("eval", 1, step, mean, 0, 0, 1, False, 0.0, {"game_reward_sd": sd}, "mpc", "both")

    steady, lucky = evaluation(100, 3.0, 1.0), evaluation(200, 4.0, 12.0)  # 16 games each
    assert evaluation_evidence([lucky], 16) < evaluation_evidence([steady], 16) < 3.0
    assert best_evaluation([steady, lucky], 16) == (100, evaluation_evidence([steady], 16))


def test_pfsp_is_refused_with_one_opponent():
    with pytest.raises(TrainingError, match="pfsp draws from a pool"):
        training_config("ql", "tracker", episodes=2, steps=None, seed=0, sampling="pfsp")
    with pytest.raises(TrainingError, match="--sampling must be one of"):
        training_config("ql", "tracker,cpu", episodes=2, steps=None, seed=0, sampling="elo")
