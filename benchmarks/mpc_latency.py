"""MPC decision latency over a real game's consecutive decisions (agents/mpc, agents/tasks/pong.py).

Each decision is the whole of MPCPlayer.act in Pong: features, the ball model's intercept, the coasted paddle,
the QP vector update, the warm-started OSQP solve and the mapping to stay/up/down. Targets: p50 ≤ 52 µs,
p99 ≤ 180 µs (goal 40 / 150 µs). Wall-clock time is printed, and the thread's CPU time beside it: on a
shared machine the wall-clock tail is the scheduler's (preemption by other processes), not the solver's.

Usage: PYTHONPATH=$PWD python benchmarks/mpc_latency.py --points 5 --seed 0
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from agents.entrants import resolve
from agents.mpc.player import MPCPlayer
from agents.tasks.pong import PongControl
from tournaments.play.match import play_match
from tournaments.play.rules import GameRules


class TimedMPC(MPCPlayer):
    """The ``mpc`` player in Pong, timing every decision."""

    def __init__(self) -> None:
        super().__init__(PongControl())
        self.seconds: list[float] = []
        self.cpu_seconds: list[float] = []

    def act(self, observation: dict) -> int:
        started, cpu_started = time.perf_counter(), time.thread_time()
        action = super().act(observation)
        self.seconds.append(time.perf_counter() - started)
        self.cpu_seconds.append(time.thread_time() - cpu_started)
        return action


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=5, help="points to win the game played")
    parser.add_argument("--max-steps", type=int, default=5000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    agent = TimedMPC()
    play_match(
        resolve("mpc"), resolve("cpu"), 1, args.seed, GameRules(args.points, args.max_steps), agents={"right": agent}
    )
    print(
        f"{len(agent.seconds)} consecutive decisions ({agent.task.qp.solves} QP solves, "
        f"{agent.task.qp.failures} failed)"
    )
    for clock, seconds in (("wall-clock", agent.seconds), ("thread CPU", agent.cpu_seconds)):
        micros = 1e6 * np.array(seconds)
        p50, p90, p99 = np.percentile(micros, [50, 90, 99])
        print(f"  {clock}: p50 {p50:.1f} us  p90 {p90:.1f} us  p99 {p99:.1f} us  max {micros.max():.1f} us")


if __name__ == "__main__":
    main()
