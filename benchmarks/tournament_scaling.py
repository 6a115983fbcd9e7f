"""Tournament wall time with one worker and with two, measured side by side in one run.

The same small round robin (real games, a fresh results file each time) is played by
:func:`tournaments.competitions.roundrobin.run_tournament` with ``--workers 1`` and ``--workers 2`` (a pool
of one process and of two, the start of the pool included). Target: speed-up >= 1.8.
On a machine that other jobs share two workers cannot get two cores, so it also prints the load
average and the machine's own ceiling at that moment: how much faster two copies of one match run
side by side in two processes than one alone (2.0 on two free cores).

    .venv/bin/python benchmarks/tournament_scaling.py [--games 2] [--points 5] [--repeats 2]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

from agents.spec import split_specs
from tournaments.competitions.executors import LocalExecutor, run_job
from tournaments.competitions.roundrobin import run_tournament
from tournaments.competitions.schedule import MatchTask, canonical_players, schedule
from tournaments.play.rules import GameRules
from tournaments.results.configs import TournamentConfig

# Six players, 25 matches: with only a handful of matches the longest one bounds the two-worker time and the
# benchmark measures match granularity rather than the executor (4 players, 9 matches: 1.63 on this machine).
PLAYERS = "random,tracker,cpu,tracker(deadzone=4.0),tracker(deadzone=8.0),random(actions=2)"


def wall_time(config: TournamentConfig, workers: int) -> float:
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        run_tournament(Path(folder) / "scaling.db", config, LocalExecutor(workers))
        return time.perf_counter() - started


def ceiling(task: MatchTask) -> float:
    """Two copies of ``task`` at once in two warm processes, against one alone in this process."""
    started = time.perf_counter()
    run_job(task)
    alone = time.perf_counter() - started
    with ProcessPoolExecutor(2, get_context("forkserver")) as pool:
        list(pool.map(abs, range(2)))  # both processes started
        started = time.perf_counter()
        list(pool.map(run_job, [task, task]))
        return 2 * alone / (time.perf_counter() - started)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--agents", default=PLAYERS, help="comma-separated player specs")
    parser.add_argument("--games", type=int, default=2, help="games per side of every pair")
    parser.add_argument("--points", type=int, default=5, help="points that win a game")
    parser.add_argument("--repeats", type=int, default=2, help="rounds (interleaved; the best of each is kept)")
    args = parser.parse_args()
    players = canonical_players(split_specs(args.agents))
    rules = GameRules(args.points, 20_000, timing="simultaneous")
    config = TournamentConfig(players, args.games, seed=0, rules=rules, learn=False)
    tasks = schedule(config)
    print(f"{len(tasks)} matches, {sum(t.games for t in tasks)} games to {args.points}; {os.cpu_count()} CPUs")
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    longest = max(tasks, key=lambda task: task.games)
    print(f"ceiling before: {ceiling(longest):.2f} (two copies of one match side by side vs one alone)")
    best: dict[int, float] = {}
    for _ in range(args.repeats):
        for workers in (1, 2):
            best[workers] = min(best.get(workers, float("inf")), wall_time(config, workers))
    print(f"load average after:  {os.getloadavg()[0]:.2f}")
    print(f"ceiling after: {ceiling(longest):.2f}")
    for workers, seconds in best.items():
        print(f"--workers {workers}: {seconds:6.1f} s")
    print(f"speed-up: {best[1] / best[2]:.2f}  (target >= 1.8)")


if __name__ == "__main__":
    main()
