"""What ``--workers 1`` pays for its supervision: the wall time of one small tournament's matches (random,
tracker and cpu, 1 game a side to 1 point: 3 matches) played in this process one after the other, or on a
pool of one supervised worker (:class:`~tournaments.competitions.executors.LocalExecutor`), its start
included. Each mode runs in a fresh process (the pool's fork server starts once per process, as once per
command), the modes interleaved round by round, so that both see the same load.

    .venv/bin/python benchmarks/one_worker_pool.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

from tournaments.competitions.executors import LocalExecutor, run_job
from tournaments.competitions.schedule import schedule
from tournaments.results.configs import TournamentConfig

MODES = ("in-process", "pool")


def play(mode: str) -> float:
    """Seconds to play the matches in ``mode``, the game code already imported (as a command has it)."""
    jobs = schedule(TournamentConfig(("random", "tracker", "cpu"), 1, 0, 1, 20_000, False))
    started = time.perf_counter()
    records = list(LocalExecutor(1).run(jobs)) if mode == "pool" else [run_job(job) for job in jobs]
    assert all(record.error is None for record in records), [record.error for record in records]
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3, help="rounds (each mode once a round)")
    parser.add_argument("--mode", choices=MODES, help=argparse.SUPPRESS)  # one measurement, in this process
    args = parser.parse_args()
    if args.mode is not None:
        print(f"{play(args.mode):.2f}")
        return
    times: dict[str, list[float]] = {mode: [] for mode in MODES}
    for _ in range(args.repeats):
        for mode in MODES:
            out = subprocess.run([sys.executable, __file__, "--mode", mode], check=True, capture_output=True, text=True)
            times[mode].append(float(out.stdout))
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    for mode, seconds in times.items():
        print(f"{mode}: {' / '.join(f'{s:.1f}' for s in sorted(seconds))} s")


if __name__ == "__main__":
    main()
