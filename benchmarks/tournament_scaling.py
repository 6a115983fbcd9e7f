"""Tournament wall time with one worker and with two, measured side by side in one run.

The same small round robin (real games, a fresh results file each time) is played by
:func:`tournaments.tournament.run_tournament` with ``--workers 1`` (in this process) and
``--workers 2`` (a pool of two spawned processes, its start-up included). Target: speed-up >= 1.8.
The load average is printed too: on a machine that other jobs share, two workers cannot get two cores.

    .venv/bin/python benchmarks/tournament_scaling.py [--games 2] [--points 5] [--repeats 1]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from agents.spec import split_specs
from tournaments.executors import LocalExecutor
from tournaments.schedule import TournamentConfig, canonical_players, schedule
from tournaments.tournament import run_tournament

PLAYERS = "random,tracker,tracker(deadzone=4.0),cpu"


def wall_time(config: TournamentConfig, workers: int) -> float:
    with tempfile.TemporaryDirectory() as folder:
        started = time.perf_counter()
        run_tournament(Path(folder) / "scaling.db", config, LocalExecutor(workers))
        return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--agents", default=PLAYERS, help="comma-separated player specs")
    parser.add_argument("--games", type=int, default=2, help="games per side of every pair")
    parser.add_argument("--points", type=int, default=5, help="points that win a game")
    parser.add_argument("--repeats", type=int, default=1, help="rounds (interleaved; the best of each is kept)")
    args = parser.parse_args()
    players = canonical_players(split_specs(args.agents))
    config = TournamentConfig(players, args.games, seed=0, points_to_win=args.points, max_steps=20_000, learn=False)
    tasks = schedule(config)
    print(f"{len(tasks)} matches, {sum(t.games for t in tasks)} games to {args.points}; {os.cpu_count()} CPUs")
    print(f"load average before: {os.getloadavg()[0]:.2f}")
    best: dict[int, float] = {}
    for _ in range(args.repeats):
        for workers in (1, 2):
            best[workers] = min(best.get(workers, float("inf")), wall_time(config, workers))
    print(f"load average after:  {os.getloadavg()[0]:.2f}")
    for workers, seconds in best.items():
        print(f"--workers {workers}: {seconds:6.1f} s")
    print(f"speed-up: {best[1] / best[2]:.2f}  (target >= 1.8)")


if __name__ == "__main__":
    main()
