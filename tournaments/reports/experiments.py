"""An experiment's files: every episode of its runs as a CSV (and the runs read back from one), its paired
contrasts as a CSV, and their JSON summary (:mod:`tournaments.results.experiments` computes them)."""

from __future__ import annotations

import csv
import io
from dataclasses import asdict
from pathlib import Path

from arena.core.files import write_text
from tournaments.results.experiments import Contrast, RunResult, Variant

ROW_FIELDS = (
    "panel",
    "label",
    "spec",
    "seed",
    "episode",
    "game_reward",
    "steps",
    "truncated",
    "wall_s",
    "mpc_share",
    "ql_in_shaped_share",
    "q_states",
    "q_table_mb",
)


def write_results(results: list[RunResult], csv_path: Path) -> None:
    """All episodes as CSV rows, written atomically."""
    buffer = io.StringIO(newline="")
    writer = csv.DictWriter(buffer, fieldnames=ROW_FIELDS)
    writer.writeheader()
    for result in results:
        writer.writerows(result.rows)
    write_text(csv_path, buffer.getvalue())


def load_results(csv_path: Path) -> list[RunResult]:
    """The runs of a CSV written by :func:`write_results`."""
    runs: dict[tuple[str, str, str, int], list[dict[str, object]]] = {}
    with open(csv_path, newline="") as file:
        for row in csv.DictReader(file):
            runs.setdefault((row["panel"], row["label"], row["spec"], int(row["seed"])), []).append(row)
    return [RunResult(Variant(panel, label, spec), seed, rows) for (panel, label, spec, seed), rows in runs.items()]


CONTRAST_FIELDS = (
    "label",
    "spec",
    "seeds",
    "late_mean_per_seed",
    "late_mean",
    "late_ci95_low",
    "late_ci95_high",
    "difference_per_seed",
    "difference",
    "difference_ci95_low",
    "difference_ci95_high",
    "ci_excludes_zero",
)


def contrast_row(contrast: Contrast) -> dict[str, object]:
    """A contrast as a row of :data:`CONTRAST_FIELDS`: values to 4 decimals, per-seed ones joined by spaces,
    a missing one (an interval of one seed, a difference without the baseline) an empty cell."""

    def cell(value: float | None) -> str:
        return "" if value is None else f"{value:.4f}"

    late, difference = contrast.ci95 or (None, None), contrast.difference_ci95 or (None, None)
    return {
        "label": contrast.label,
        "spec": contrast.spec,
        "seeds": " ".join(map(str, contrast.seeds)),
        "late_mean_per_seed": " ".join(map(cell, contrast.late_mean)),
        "late_mean": cell(contrast.mean),
        "late_ci95_low": cell(late[0]),
        "late_ci95_high": cell(late[1]),
        "difference_per_seed": " ".join(map(cell, contrast.difference)),
        "difference": cell(contrast.difference_mean),
        "difference_ci95_low": cell(difference[0]),
        "difference_ci95_high": cell(difference[1]),
        "ci_excludes_zero": "" if contrast.excludes_zero is None else int(contrast.excludes_zero),
    }


def write_contrasts(contrasts: list[Contrast], csv_path: Path) -> None:
    """One row per variant (:func:`contrast_row`), written atomically."""
    buffer = io.StringIO(newline="")
    writer = csv.DictWriter(buffer, fieldnames=CONTRAST_FIELDS)
    writer.writeheader()
    writer.writerows(map(contrast_row, contrasts))
    write_text(csv_path, buffer.getvalue())


def contrasts_summary(contrasts: list[Contrast], baseline: str, episodes: int) -> dict[str, object]:
    """The JSON summary of the contrasts: the baseline, the episodes averaged and every variant."""
    return {
        "baseline": baseline,
        "late_episodes": [episodes // 2 + 1, episodes],
        "confidence": "95 % Student-t interval over seeds",
        "variants": [asdict(contrast) | {"excludes_zero": contrast.excludes_zero} for contrast in contrasts],
    }
