"""The summary table of an ``arena experiment`` CSV (targets per seed, run minutes, Q-table memory).

Usage: PYTHONPATH=$PWD python benchmarks/experiment_summary.py runs/fig3/fig3.csv
"""

from __future__ import annotations

import sys
from pathlib import Path

from rich.console import Console

from arena.commands.experiment import summary_table
from tournaments.experiments import load_results


def main() -> None:
    results = load_results(Path(sys.argv[1]))
    Console(width=200).print(summary_table(results, max(len(result.rows) for result in results)))


if __name__ == "__main__":
    main()
