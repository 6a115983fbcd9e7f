"""Why Figure 4's r̄ sweep plays identical games here: a check on two real learning runs.

With r̲ = 0, the values Algorithm 1's shaping writes are r̄ times numbers that do not depend on r̄ (eq. 2
is linear in the reward, and a shaped update bootstraps from the MPC state that follows), except in the
few states where a point's ±1 reward mixes in. Scaling r̄ then scales those rows of Q and leaves every
greedy choice, and so every game, unchanged. This trains ``mprl(r_agree=A)`` and ``mprl(r_agree=B)`` on
the same seed and compares: the game rewards, the states in the two Q-tables, the rows where
Q_B = (B/A)·Q_A, and the rows where the greedy actions (the sets of tied best actions) agree.

    PYTHONPATH=$PWD .venv/bin/python benchmarks/shaping_scale.py [--episodes 3] [--seed 0] [--r-agree 0.1 0.5]
"""

from __future__ import annotations

import argparse

import numpy as np

from agents.qlearning.table import QTable
from tournaments.competitions.training.config import training_config
from tournaments.competitions.training.loop import train


def best_actions(q: QTable, state: tuple[int, ...]) -> frozenset[int]:
    values = q.values(state)
    return frozenset(np.flatnonzero(values == values.max()).tolist())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--r-agree", type=float, nargs=2, default=(0.1, 0.5), metavar=("A", "B"))
    args = parser.parse_args()
    (a, b), runs = args.r_agree, []
    for r_agree in (a, b):
        run = train(training_config(f"mprl(r_agree={r_agree})", "cpu", args.episodes, None, args.seed))
        agent = run.learner
        runs.append((agent.q, [point.game_reward for point in run.curve]))
        print(f"mprl(r_agree={r_agree}): game rewards {runs[-1][1]}, {len(agent.q)} Q-table states")
    (qa, rewards_a), (qb, rewards_b) = runs
    states = qa.states()
    scaled = sum(np.allclose(qb.values(s), b / a * qa.values(s), rtol=1e-9, atol=1e-12) for s in states)
    same_greedy = sum(best_actions(qa, s) == best_actions(qb, s) for s in states)
    print(f"same games: {rewards_a == rewards_b}; same states: {set(states) == set(qb.states())}")
    n = len(states)
    print(f"rows with Q_B = {b / a:g}·Q_A: {scaled} of {n}; rows with the same greedy actions: {same_greedy} of {n}")


if __name__ == "__main__":
    main()
