"""A learning curve as CSV: one row per curve point (training game or evaluation), the learner's
statistics as extra columns. The one writer for every training run and every learner."""

from __future__ import annotations

import csv
import io
from dataclasses import fields

from tournaments.results.records import CurvePoint

COLUMNS = tuple(f.name for f in fields(CurvePoint) if f.name != "stats")


def _cell(value: object) -> object:
    """Whole numbers as integers (an episode's points), booleans as 0/1, other floats to 6 digits."""
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, float):
        return int(value) if value.is_integer() else f"{value:.6g}"
    return value


def curve_csv(curve: list[CurvePoint]) -> str:
    """The CSV text of a learning curve."""
    stat_names = sorted({name for point in curve for name in point.stats})
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow([*COLUMNS, *stat_names])
    for point in curve:
        row = [_cell(getattr(point, column)) for column in COLUMNS]
        writer.writerow(row + [_cell(float(point.stats.get(name, float("nan")))) for name in stat_names])
    return buffer.getvalue()
