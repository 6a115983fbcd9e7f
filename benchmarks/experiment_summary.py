"""The summary table of ``arena experiment`` CSVs (targets per seed, run minutes, Q-table memory), and
optionally one figure of all of them (e.g. fig3's MPRL and MPC/Q-L runs made with different sizes).
An ``arena train`` learning curve (``DIR/curve.csv``) is read as one run labelled ``DIR``.

``--baseline SPEC`` pairs every spec of all the CSVs with ``SPEC``'s runs seed by seed, as ``arena experiment
ablation`` pairs its variants (:func:`~tournaments.results.experiments.paired_contrasts`), so that runs
of one experiment made in parts (e.g. ``--only`` into two folders) are compared as one; ``--contrasts``
also writes that table as CSV.

Usage: PYTHONPATH=$PWD python benchmarks/experiment_summary.py runs/a/fig3.csv [runs/b/curve.csv] [--png out.png]
       [--baseline mprl [--contrasts out.csv]]
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from rich.console import Console

from arena.cli.commands.experiment import contrast_table, summary_table
from arena.core.files import write_bytes
from tournaments.reports.experiments import load_results, write_contrasts
from tournaments.reports.figures.curves import learning_curves_figure
from tournaments.results.experiments import RunResult, Variant, curve_panels, paired_contrasts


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
    parser.add_argument("--baseline", help="pair every spec of the CSVs with this spec's runs, seed by seed")
    parser.add_argument("--contrasts", type=Path, help="with --baseline: write the paired table as CSV here")
    args = parser.parse_args()
    if args.contrasts is not None and args.baseline is None:
        parser.error("--contrasts needs --baseline")
    console = Console(width=200)
    for path in args.csv:
        results = load(path)
        console.print(path)
        console.print(summary_table(results, max(len(result.rows) for result in results)))
    if args.baseline is not None:
        runs = [result for path in args.csv for result in load(path)]
        if not any(result.variant.spec == args.baseline for result in runs):
            parser.error(f"--baseline {args.baseline}: no run of that spec in the CSVs")
        contrasts = paired_contrasts(runs, args.baseline)
        console.print(contrast_table(contrasts, args.baseline, max(len(result.rows) for result in runs)))
        if args.contrasts is not None:
            write_contrasts(contrasts, args.contrasts)
            console.print(f"wrote {args.contrasts}")
    if args.png is not None:
        panels = curve_panels([result for path in args.csv for result in load(path)])
        title = "game reward vs episode against the Atari CPU (mean, 95 % band over seeds)"
        write_bytes(args.png, learning_curves_figure(panels, title))
        console.print(f"wrote {args.png}")


if __name__ == "__main__":
    main()
