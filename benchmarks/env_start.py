"""Start of a Pong env: the CPU time of creating the two-player arena and its first seeded reset (which
loads the ROM: :class:`~arena.worlds.pong.emulator.TwoPlayerPong`), measured in a fresh process after its
imports, and the wall and CPU time (user and system) of ``arena play tracker vs random --games 1 --points 1``
as a fresh process.
With ``--compare`` the same run against other checkouts too (``PYTHONPATH`` set to each), interleaved
round by round, so that checkouts measured on a loaded machine see the same load. The median and the
minimum of each.

    .venv/bin/python benchmarks/env_start.py [--repeats 5] [--compare /tmp/old-checkout]
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ENV_START = """
import time
from arena.worlds.pong.two_player import PongArena
started = time.process_time()
PongArena(obs_type="features").reset(seed=0)
print(time.process_time() - started)
"""
PLAY = ["play", "tracker", "vs", "random", "--games", "1", "--points", "1"]


def run(command: list[str], root: Path) -> str:
    """Run ``command`` in ``root`` with its code first on the path (a command's folder is first on its
    path); it must succeed. Its output."""
    env = {**os.environ, "PYTHONPATH": str(root), "OMP_NUM_THREADS": "1"}
    return subprocess.run(command, cwd=root, env=env, check=True, capture_output=True, text=True).stdout


def env_start_seconds(root: Path) -> float:
    """The CPU seconds of one env's creation and first seeded reset, in a fresh process on ``root``'s code."""
    return float(run([sys.executable, "-c", ENV_START], root).split()[-1])


def play_seconds(root: Path) -> tuple[float, float]:
    """The wall time and the CPU time (user and system) of one ``arena play`` of :data:`PLAY` on
    ``root``'s code."""
    before, started = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
    run([sys.executable, "-m", "arena.cli.app", *PLAY], root)
    wall, after = time.perf_counter() - started, resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, after.ru_utime + after.ru_stime - before.ru_utime - before.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=5, help="runs of each measurement (interleaved rounds)")
    parser.add_argument("--compare", type=Path, nargs="*", default=[], help="other checkouts to time beside this one")
    args = parser.parse_args()
    roots = [ROOT, *(path.resolve() for path in args.compare)]
    start, play = "env + first seeded reset, CPU s", "arena " + " ".join(PLAY)
    measures = [start, f"{play}, wall s", f"{play}, CPU s"]
    times: dict[tuple[str, Path], list[float]] = {(name, root): [] for name in measures for root in roots}
    for _ in range(args.repeats):
        for root in roots:
            times[start, root].append(env_start_seconds(root))
        for root in roots:
            wall, cpu = play_seconds(root)
            times[f"{play}, wall s", root].append(wall)
            times[f"{play}, CPU s", root].append(cpu)
    print(f"{args.repeats} runs each (median / min)")
    width = max(map(len, measures))
    print(f"{'':<{width}}  " + "  ".join(f"{root!s:>24}" for root in roots))
    for name in measures:
        cells = [f"{statistics.median(times[name, root]):.3f} / {min(times[name, root]):.3f}" for root in roots]
        print(f"{name:<{width}}  " + "  ".join(f"{cell:>24}" for cell in cells))


if __name__ == "__main__":
    main()
