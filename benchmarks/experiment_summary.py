"""The summary table of ``arena experiment`` CSVs (targets per seed, run minutes, Q-table memory), and
optionally one figure of all of them (e.g. fig3's MPRL and MPC/Q-L runs made with different sizes).
An ``arena train`` learning curve (``DIR/curve.csv``) is read as one run labelled ``DIR``.

Usage: PYTHONPATH=$PWD python benchmarks/experiment_summary.py runs/a/fig3.csv [runs/b/curve.csv] [--png out.png]
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from rich.console import Console

from arena.cli.commands.experiment import summary_table
from arena.core.files import write_bytes
from tournaments.competitions.experiments import RunResult, Variant, curve_panels, load_results
from tournaments.reports.figures.curves import learning_curves_figure


def load(path: Path) -> list[RunResult]:
    """The runs of an experiment CSV, or the one run of an ``arena train`` curve."""
    with open(path, newline="") as file:
        is_curve = "panel" not in next(csv.reader(file))
    if not is_curve:
        return load_results(path)
    with open(path, newline="") as file:
        rows: list[dict[str, object]] = list(csv.DictReader(file))
    return [RunResult(Variant("arena train", path.parent.name, path.parent.name), 0, rows)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("csv", nargs="+", type=Path)
    parser.add_argument("--png", type=Path, help="also draw every run of these CSVs in one figure")
    args = parser.parse_args()
    console = Console(width=200)
    for path in args.csv:
        results = load(path)
        console.print(path)
        console.print(summary_table(results, max(len(result.rows) for result in results)))
    if args.png is not None:
        panels = curve_panels([result for path in args.csv for result in load(path)])
        title = "game reward vs episode against the Atari CPU (mean, 95 % band over seeds)"
        write_bytes(args.png, learning_curves_figure(panels, title))
        console.print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
