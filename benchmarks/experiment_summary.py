"""The summary table of ``arena experiment`` CSVs (targets per seed, run minutes, Q-table memory), and
optionally one figure of all of them (e.g. fig3's MPRL and MPC/Q-L runs made with different sizes).

Usage: PYTHONPATH=$PWD python benchmarks/experiment_summary.py runs/a/fig3.csv [runs/b/fig3.csv] [--png out.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

from rich.console import Console

from arena.commands.experiment import summary_table
from tournaments.experiments import load_results
from tournaments.plots import plot_curves


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csv", nargs="+", type=Path)
    parser.add_argument("--png", type=Path, help="also draw every run of these CSVs in one figure")
    args = parser.parse_args()
    console = Console(width=200)
    for path in args.csv:
        results = load_results(path)
        console.print(path)
        console.print(summary_table(results, max(len(result.rows) for result in results)))
    if args.png is not None:
        panels: dict[str, dict[str, list[list[int]]]] = {}
        for path in args.csv:
            for result in load_results(path):
                panels.setdefault(result.variant.panel, {}).setdefault(result.variant.label, []).append(result.rewards)
        plot_curves(args.png, panels, "game reward vs episode against the Atari CPU (mean, 95 % band over seeds)")
        console.print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
