"""``mprl-plus`` (issue 13, beyond the paper): registered with its own task and crediting, the paper's
``mprl`` untouched, the hit zone handed over as documented on real games, each hit credited with its
outcome, ``alpha=0`` frozen, and a short seeded run that learns: Q changes, and in a hit-zone state
where staying lost a point the greedy action is no longer "stay"."""

from __future__ import annotations

import numpy as np
import pytest

from agents import registry
from agents.entrants import resolve
from agents.mprl.crediting import RETURNED, HitCrediting
from agents.mprl.player import MPRLPlayer
from agents.mprl.plus import MPRLPlusPlayer
from agents.parameters import ParameterError
from agents.qlearning.table import QTable
from agents.tasks.pong import PongHandover, PongHitZone
from arena.worlds.pong.actions import STAY
from arena.worlds.pong.ball import predict_intercept
from arena.worlds.pong.perception import PongFeatures
from tournaments.competitions.experiments import BASELINES, EXPERIMENTS
from tournaments.competitions.training.config import training_config
from tournaments.competitions.training.loop import train
from tournaments.play.match import play_match
from tournaments.play.rules import GameRules


def test_mprl_plus_is_registered_with_its_task_and_crediting_and_mprl_keeps_the_papers():
    plus = registry.create("mprl-plus")
    assert type(plus) is MPRLPlusPlayer and isinstance(plus.task, PongHitZone)
    claimed = (plus.crediting, plus.epsilon, plus.q.tie_action, plus.q.alpha, plus.q.gamma)
    assert claimed == ("hits", 0.01, STAY, 0.3, 0.7)
    assert (plus.task.h_y, plus.task.last_steps) == (5.0, 2)
    paper = registry.create("mprl@fresh")
    assert type(paper) is MPRLPlayer and isinstance(paper.task, PongHandover) and paper.crediting == "paper"
    assert "mprl-plus" in registry.names("pong") and "mprl-plus" not in registry.names("pendulum")
    with pytest.raises(ParameterError, match="crediting"):
        registry.create("mprl(crediting=hits)", world="pendulum")


class Ball:
    """A scripted ball: observations are dicts {"heading": +1 coming, −1 going away, 0 out of play}."""

    def ball_heading(self, observation):
        return observation["heading"]


COMING, AWAY, GONE = {"heading": 1}, {"heading": -1}, {"heading": 0}


def test_hit_crediting_gives_each_approach_the_outcome_of_its_hit():
    q, hits, ball = QTable(3, alpha=0.5, gamma=0.7, tie_action=STAY), HitCrediting(), Ball()
    hits.step(q, ball, COMING, (1,), 1)
    hits.step(q, ball, COMING, (2,), None)  # MPC acted: not Q-L's decision
    hits.step(q, ball, COMING, (3,), 2)
    hits.step(q, ball, AWAY, (9,), None)  # your hit
    assert len(q) == 0  # its outcome is not known yet
    hits.step(q, ball, COMING, (4,), 0)  # returned: the hit earned 0
    assert q.values((1,)).tolist() == [0, 0, 0] and q.values((3,)).tolist() == [0, 0, 0] and len(q) == 2
    hits.step(q, ball, AWAY, (9,), None)  # (4,) hit ...
    hits.step(q, ball, COMING, (1,), 1)  # ... returned (0); (1,) is decided again ...
    hits.step(q, ball, AWAY, (9,), None)
    hits.step(q, ball, COMING, (4,), 0)  # ... and returned again in this rally: a loop, it costs
    assert q.values((1,))[1] == pytest.approx(0.5 * RETURNED) and q.values((4,)).tolist() == [0, 0, 0]
    hits.step(q, ball, AWAY, (9,), None)  # your second hit ...
    hits.step(q, ball, GONE, (9,), None)  # ... goes out of play
    hits.point(q, +1)  # and wins the point
    assert q.values((4,))[0] == pytest.approx(0.5)
    hits.step(q, ball, COMING, (5,), 1)
    hits.step(q, ball, GONE, (9,), None)  # the ball passed you
    hits.point(q, -1)
    assert q.values((5,))[1] == pytest.approx(-0.5)
    assert q.values((1,))[1] == pytest.approx(0.5 * RETURNED)  # nothing credited twice
    hits.step(q, ball, COMING, (1,), 1)  # a new rally: its first return costs nothing
    hits.step(q, ball, AWAY, (9,), None)
    hits.step(q, ball, COMING, (6,), 0)
    assert q.values((1,))[1] == pytest.approx(0.5 * 0.5 * RETURNED)


def test_the_hit_zone_is_handed_over_as_documented_on_real_games():
    """A PongHitZone fed the observations of real games: MPC outside the zone (defending, or back to
    mid-court), "stay" in it until the last ``last_steps`` steps, None (Q-L) in those; and the states
    of the three never meet."""
    task, seen = PongHitZone(), {"mpc": 0, "wait": 0, "ql": 0}

    class Probe(MPRLPlusPlayer):
        def act(self, observation):
            f = PongFeatures.from_array(observation["features"])
            hit = predict_intercept(f.ball_x, f.ball_y, f.ball_vx, f.ball_vy) if f.ball_visible else None
            action, state = task.model_action(observation), task.state(observation)
            in_zone = hit is not None and abs(hit.y - f.paddle_y) <= task.h_y
            if not in_zone:
                assert action is not None and (state == task.NO_BALL or (abs(state[0]), state[1:]) == (1, (0, 0)))
                seen["mpc"] += 1
            elif hit.steps > task.last_steps:
                assert action == STAY and state[1] == task.last_steps + 1
                seen["wait"] += 1
            else:
                assert action is None and state[1] == hit.steps and state != task.NO_BALL
                seen["ql"] += 1
            return super().act(observation)

    probe = Probe(PongHitZone(), epsilon=0.01, ties="stay", crediting="hits")
    probe.training = False
    play_match(resolve("mprl-plus"), resolve("cpu"), 1, 0, rules=GameRules(3), agents={"right": probe})
    assert min(seen.values()) > 20, seen


def table(q: QTable) -> dict:
    return {state: q.values(state).tolist() for state in q.states()}


@pytest.mark.slow
def test_alpha_0_freezes_mprl_plus_and_a_short_seeded_run_learns_where_staying_lost():
    frozen = train(training_config("mprl-plus(alpha=0)", "cpu", episodes=1, steps=None, seed=0, rules=GameRules(5)))
    assert table(frozen.learner.q) == {}
    run = train(training_config("mprl-plus", "cpu", episodes=2, steps=None, seed=0, rules=GameRules(5)))
    q, task = run.learner.q, run.learner.task
    decided = [s for s in q.states() if s != task.NO_BALL and 1 <= s[1] <= task.last_steps]
    assert decided, "no hit-zone decision was credited"
    # where staying lost (Q < 0) while another move has not: learning should move the paddle there
    lost_by_staying = [s for s in decided if q.values(s)[STAY] < 0 <= q.values(s).max()]
    assert lost_by_staying, "no point was lost while staying in the zone"
    fresh, rng = QTable(3, tie_action=STAY), np.random.default_rng(0)
    assert {fresh.greedy(s, rng) for s in lost_by_staying} == {STAY}  # an untrained table stays there
    assert STAY not in {q.greedy(s, rng) for s in lost_by_staying}  # the trained one moves


def test_the_plus_experiment_pairs_mprl_plus_with_itself_unlearning_and_with_the_papers_crediting():
    variants = {v.label: v.spec for v in EXPERIMENTS["plus"]()}
    assert BASELINES["plus"] == variants["MPRL-plus"] == "mprl-plus"
    built = {label: registry.create(f"{spec}@fresh") for label, spec in variants.items()}
    assert {label: (type(p).__name__, p.q.alpha, p.crediting) for label, p in built.items()} == {
        "MPRL-plus": ("MPRLPlusPlayer", 0.3, "hits"),
        "α=0 (no learning)": ("MPRLPlusPlayer", 0.0, "hits"),
        "paper's crediting": ("MPRLPlusPlayer", 0.3, "paper"),
        "MPRL (paper)": ("MPRLPlayer", 0.7, "paper"),
    }


@pytest.mark.parametrize("spec", ["mprl(alpha=0)", "mprl-plus(alpha=0)"])
def test_a_player_that_learns_nothing_saves_and_loads_its_empty_table(tmp_path, spec):
    """With α = 0 r̄/r̲ write nothing, so no state is flagged as shaped: its checkpoint (which keeps the
    flagged states beside the table) saves and loads."""
    run = train(training_config(f"{spec}@fresh", "cpu", episodes=1, steps=None, seed=0, rules=GameRules(2)))
    assert len(run.learner.q) == 0 and run.learner.flagged_states() == set()
    run.learner.save(tmp_path / "frozen.ckpt")
    loaded = registry.create(f"{spec}@{tmp_path / 'frozen.ckpt'}")
    assert len(loaded.q) == 0
