"""Start-up time of the ``arena`` command: the wall time of ``arena --help``, ``arena --version`` and a
resumed ``arena tournament --agents mprl,mpc,ql`` whose every match is already stored, beside a bare
``python -c pass`` (the interpreter's own start), each run as a fresh process. With ``--compare`` the same
commands run against other checkouts too (``PYTHONPATH`` set to each), interleaved round by round, so that
checkouts measured on a loaded machine see the same load. The median and the minimum of each.

    .venv/bin/python benchmarks/cli_startup.py [--repeats 10] [--compare /tmp/old-checkout]

The tournament is first played once per checkout into its own results file in a temporary folder
(``--games`` games a side to ``--points`` points, one worker); every timed run then finds all of its
matches stored and only reads them back, rates them and prints the tables.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
AGENTS = "mprl,mpc,ql"


def arena_command() -> list[str]:
    """The ``arena`` console script of this interpreter's environment, or the app run as a module."""
    script = Path(sys.executable).with_name("arena")
    return [str(script)] if script.is_file() else [sys.executable, "-m", "arena.cli.app"]


def run(command: list[str], root: Path) -> None:
    """Run ``command`` with ``root``'s code first on the path, its output discarded; it must succeed."""
    env = {**os.environ, "PYTHONPATH": str(root)}
    subprocess.run(command, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def seconds(command: list[str], root: Path) -> float:
    """The wall time of one :func:`run` of ``command``."""
    started = time.perf_counter()
    run(command, root)
    return time.perf_counter() - started


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=10, help="runs of each command (interleaved rounds)")
    parser.add_argument("--compare", type=Path, nargs="*", default=[], help="other checkouts to time beside this one")
    parser.add_argument("--games", type=int, default=1, help="games a side of the stored tournament")
    parser.add_argument("--points", type=int, default=1, help="points that win a game of the stored tournament")
    args = parser.parse_args()
    roots = [ROOT, *(path.resolve() for path in args.compare)]
    arena = arena_command()
    with tempfile.TemporaryDirectory() as folder:
        tournament = ["tournament", "--agents", AGENTS, "--games", str(args.games), "--points", str(args.points)]
        commands: dict[str, dict[Path, list[str]]] = {
            "python -c pass": {root: [sys.executable, "-c", "pass"] for root in roots},
            "arena --help": {root: [*arena, "--help"] for root in roots},
            "arena --version": {root: [*arena, "--version"] for root in roots},
        }
        resumed: dict[Path, list[str]] = {}
        for index, root in enumerate(roots):
            db = Path(folder) / f"results-{index}.sqlite"
            run([*arena, *tournament, "--workers", "1", "--db", str(db)], root)
            resumed[root] = [*arena, *tournament, "--db", str(db)]
        commands[f"resumed arena tournament --agents {AGENTS}"] = resumed
        times: dict[tuple[str, Path], list[float]] = {(name, root): [] for name in commands for root in roots}
        for _ in range(args.repeats):
            for name, by_root in commands.items():
                for root in roots:
                    times[name, root].append(seconds(by_root[root], root))
    print(f"{args.repeats} runs each, wall seconds (median / min)")
    width = max(map(len, commands))
    print(f"{'':<{width}}  " + "  ".join(f"{root!s:>24}" for root in roots))
    for name in commands:
        cells = [f"{statistics.median(times[name, root]):.3f} / {min(times[name, root]):.3f}" for root in roots]
        print(f"{name:<{width}}  " + "  ".join(f"{cell:>24}" for cell in cells))


if __name__ == "__main__":
    main()
