"""``arena experiment ablation`` (issue 13): α = 0 freezes Q, each variant is the player it says, the
authors' crediting of points (workingCodePong.py) on hand-made rallies, and the command end to end on
real (short) games."""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass

import numpy as np
import pytest

from agents import registry
from agents.base import Task, Transition
from agents.entrants import resolve
from agents.mpc.player import MPCPlayer
from agents.mprl.crediting import credit_point
from agents.mprl.player import MPRLPlayer
from agents.parameters import ParameterError
from agents.qlearning.table import QTable
from agents.tasks.pong import PongHandover
from arena.cli.app import app
from arena.worlds.pong.actions import STAY
from tests.helpers import runner
from tournaments.competitions import experiments
from tournaments.competitions.executors import LocalExecutor, run_job
from tournaments.competitions.experiments import EXPERIMENTS
from tournaments.competitions.training.config import training_config
from tournaments.competitions.training.loop import train
from tournaments.play.match import play_match
from tournaments.play.rules import GameRules
from tournaments.results.experiments import RunResult, Variant, paired_contrasts

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses


@dataclass
class ScriptedTask(Task):
    """Observations are dicts {"s": state, "u": MPC action or None}; action 0 stays."""

    n_actions: int = 3
    state_dim: int = 1
    stay: int = 0

    def state(self, observation):
        return observation["s"]

    def model_action(self, observation):
        return observation["u"]


def table(q: QTable) -> dict[tuple[int, ...], list[float]]:
    return {state: q.values(state).tolist() for state in q.states()}


@pytest.mark.parametrize("crediting", ["paper", "authors"])
def test_alpha_0_leaves_a_learned_q_table_exactly_as_it_was(tmp_path, crediting):
    learned = train(training_config("mprl", "cpu", episodes=1, steps=None, seed=0, rules=GameRules(2))).learner
    path = tmp_path / "mprl.npz"
    learned.save(path)
    before = table(learned.q)
    assert before  # the table starts non-empty
    spec = f"mprl(alpha=0,crediting={crediting})@{path}"
    run = train(training_config(spec, "cpu", episodes=2, steps=None, seed=1, rules=GameRules(2)))
    assert run.learner.q.alpha == 0 and run.learner.training
    assert table(run.learner.q) == before
    assert run.curve[-1].stats["q_states"] == len(before)


def test_alpha_0_plays_the_same_games_whatever_the_crediting():
    def curve(spec: str) -> list[tuple[float, int]]:
        run = train(training_config(spec, "cpu", episodes=2, steps=None, seed=3, rules=GameRules(2)))
        return [(point.game_reward, point.steps) for point in run.curve]

    assert curve("mprl(alpha=0)") == curve("mprl(alpha=0,crediting=authors)")


def test_alpha_0_with_epsilon_0_is_mpc_on_the_handover_and_stay_elsewhere():
    """The fixed controller MPRL(α=0) amounts to, stated on its own: a fresh PongHandover fed the same
    observations says what MPC does, and every other step stays."""
    player = registry.create("mprl(alpha=0,epsilon=0)@fresh")
    player.training = True
    reference = PongHandover()
    act, reset = player.act, player.reset
    actions, mismatches = [], []

    def checked_act(observation):
        action = act(observation)
        model = reference.model_action(observation)
        actions.append(action)
        if action != (STAY if model is None else model):
            mismatches.append((len(actions), action, model))
        return action

    def checked_reset(seed=None):
        reset(seed)
        reference.reset()

    player.act, player.reset = checked_act, checked_reset
    play_match(resolve("mprl(alpha=0,epsilon=0)"), resolve("cpu"), 1, 0, rules=GameRules(2), agents={"right": player})
    assert mismatches == []
    assert STAY in actions and len(set(actions)) == 3  # both: MPC moved the paddle, and it stayed


# label -> (crediting, alpha, epsilon, tie action, r̄, r̲): what each MPRL variant of the ablation claims
ABLATION_MPRL = {
    "MPRL": ("paper", 0.7, 0.01, STAY, 0.1, 0.0),
    "α=0 (no learning)": ("paper", 0.0, 0.01, STAY, 0.1, 0.0),
    "ε=0 (greedy)": ("paper", 0.7, 0.0, STAY, 0.1, 0.0),
    "r̄=r̲=0 (no shaping)": ("paper", 0.7, 0.01, STAY, 0.0, 0.0),
    "random ties": ("paper", 0.7, 0.01, None, 0.1, 0.0),
    "authors' crediting": ("authors", 0.7, 0.01, STAY, 0.1, 0.0),
    "authors' crediting, α=0": ("authors", 0.0, 0.01, STAY, 0.1, 0.0),
    "fixed: MPC or stay": ("paper", 0.0, 0.0, STAY, 0.1, 0.0),
}


def test_each_ablation_variant_builds_the_player_it_says():
    variants = EXPERIMENTS["ablation"]()
    assert {v.label for v in variants} == {*ABLATION_MPRL, "MPC"}
    assert [v.spec for v in variants if v.label == "MPRL"] == ["mprl", "mprl"]  # one run, drawn in both panels
    for variant in variants:
        player = registry.create(f"{variant.spec}@fresh")
        if variant.label == "MPC":
            assert type(player) is MPCPlayer
            continue
        assert type(player) is MPRLPlayer and len(player.q) == 0 and player.q.gamma == 0.7
        assert player.task.h_y == 5.0  # the paper's H_y everywhere
        q = player.q
        claimed = (player.crediting, q.alpha, player.epsilon, q.tie_action, player.r_agree, player.r_disagree)
        assert claimed == ABLATION_MPRL[variant.label], variant.label


def test_authors_crediting_of_a_won_rally_updates_every_decision_but_the_last_from_the_next_one():
    q = QTable(3, alpha=0.7, gamma=0.7)
    q.update((3,), 2, 1.0, None)  # Q((3,), 2) = 0.7 before the point
    decisions = [((0,), 1), ((1,), 2), ((0,), 1), ((2,), 0), ((3,), 1)]
    credit_point(q, decisions, +1)
    # in order, each bootstrapping from the next decision's state: (0,) is credited twice
    first = 0.7 * (1 + 0.7 * 0)  # Q((0,),1) from (1,), still 0
    second = 0.7 * (1 + 0.7 * first)  # Q((1,),2) from (0,), just credited
    third = 0.3 * first + 0.7 * (1 + 0.7 * 0)  # Q((0,),1) again, from (2,)
    fourth = 0.7 * (1 + 0.7 * 0.7)  # Q((2,),0) from (3,), where Q((3,),2) = 0.7
    assert q.values((0,)).tolist() == pytest.approx([0, third, 0])
    assert q.values((1,)).tolist() == pytest.approx([0, 0, second])
    assert q.values((2,)).tolist() == pytest.approx([fourth, 0, 0])
    assert q.values((3,)).tolist() == pytest.approx([0, 0, 0.7])  # the last decision is not updated


@pytest.mark.parametrize(
    ("rally", "credited"),
    [(6, [2, 3, 4]), (4, [0, 1, 2]), (3, [0, 1]), (2, [0]), (1, []), (0, [])],
)
def test_authors_crediting_of_a_lost_rally_updates_only_the_three_decisions_before_the_last(rally, credited):
    q = QTable(3, alpha=0.7, gamma=0.7)
    credit_point(q, [((i,), i % 3) for i in range(rally)], -1)
    assert sorted(state[0] for state in q.states()) == credited
    for i in credited:
        assert q.values((i,))[i % 3] == pytest.approx(-0.7)  # every successor still at 0 when it was read


def test_authors_crediting_in_the_player_credits_q_learnings_decisions_of_the_rally_only():
    def play(crediting: str, alpha: float = 0.7) -> MPRLPlayer:
        player = MPRLPlayer(ScriptedTask(), r_agree=0.0, alpha=alpha, ties="stay", crediting=crediting)
        player.reset(0)
        for state, u in [((0,), None), ((1,), 2), ((2,), None), ((3,), None)]:  # MPC acts in (1,)
            action = player.act({"s": state, "u": u})
            player.learn(Transition({"s": state}, action, 0.0, {"s": (9,)}, False, False))
        player.learn(Transition({"s": (3,)}, STAY, 1.0, {"s": (4,)}, False, False))  # the point is won
        return player

    authors = play("authors")
    assert table(authors.q) == {(0,): [pytest.approx(0.7), 0, 0], (2,): [pytest.approx(0.7), 0, 0]}
    assert authors._rally == []  # the next rally starts afresh
    assert table(play("paper").q) == {(3,): [pytest.approx(0.7), 0, 0]}  # eq. 2 on the scoring step
    assert table(play("authors", alpha=0).q) == {}


def test_the_authors_crediting_is_for_pong_only():
    with pytest.raises(ParameterError, match="crediting"):
        registry.create("mprl(crediting=authors)", world="pendulum")


def test_paired_contrasts_pair_seeds_and_give_t_intervals():
    def run(spec: str, seed: int, late: float) -> RunResult:
        return RunResult(Variant("p", spec, spec), seed, [{"game_reward": v} for v in (-21, -21, late, late)])

    results = [run("mprl", 0, 19), run("mprl", 1, 20), run("mprl", 2, 21), run("a", 0, 17), run("a", 1, 20)]
    results += [run("a", 2, 20)]
    base, other = paired_contrasts(results, "mprl")
    assert base.late_mean == [19, 20, 21] and base.difference == [0, 0, 0] and base.excludes_zero is False
    assert other.difference == [-2, 0, -1] and other.difference_mean == pytest.approx(-1)
    half = 4.302653 * 1.0 / np.sqrt(3)  # t_{0.975, 2} · sd / √n, sd of (−2, 0, −1) = 1
    assert other.difference_ci95 == pytest.approx((-1 - half, -1 + half))
    (alone,) = paired_contrasts([run("a", 0, 17)], "mprl")
    assert alone.difference == [] and alone.difference_mean is None and alone.ci95 is None


def test_the_ablation_command_writes_episodes_figure_contrasts_and_summary(tmp_path, monkeypatch):
    opponents = []
    real_train = experiments.train

    def train_and_note(config, *args, **kwargs):
        opponents.append(config.opponent)
        return real_train(config, *args, **kwargs)

    monkeypatch.setattr(experiments, "train", train_and_note)
    monkeypatch.setattr(LocalExecutor, "run", lambda _self, jobs: map(run_job, jobs))  # in this process: the patch runs
    out = tmp_path / "ablation"
    args = ["experiment", "ablation", "--only", "mprl,mprl(alpha=0),mpc", "--seeds", "2", "--episodes", "2"]
    args += ["--points", "1", "--max-steps", "400", "--workers", "1", "--vs", "tracker", "--out", str(out)]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "6 runs of 2 episodes against tracker" in result.output and "paired with mprl" in result.output
    assert opponents == ["tracker"] * 6
    with open(out / "ablation.csv") as file:
        episodes = list(csv.DictReader(file))
    assert len(episodes) == 2 * 2 * 4  # MPRL is drawn in both panels
    with open(out / "ablation-contrasts.csv") as file:
        contrasts = {row["spec"]: row for row in csv.DictReader(file)}
    assert list(contrasts) == ["mprl", "mprl(alpha=0)", "mpc"]
    for row in contrasts.values():
        assert row["seeds"] == "0 1" and len(row["difference_per_seed"].split()) == 2
        low, mean, high = (float(row[key]) for key in ("difference_ci95_low", "difference", "difference_ci95_high"))
        assert low <= mean <= high
    assert float(contrasts["mprl"]["difference"]) == 0
    summary = json.loads((out / "ablation.json").read_text())
    assert summary["opponent"] == "tracker" and summary["baseline"] == "mprl" and summary["late_episodes"] == [2, 2]
    assert [v["spec"] for v in summary["variants"]] == list(contrasts)
    assert all(len(v["difference_ci95"]) == 2 for v in summary["variants"])
    assert (out / "ablation.png").read_bytes().startswith(b"\x89PNG")
