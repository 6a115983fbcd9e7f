"""``arena results FILE``: the standings and head-to-head table of a stored tournament, again."""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Annotated

import typer

from arena.cli.commands.common import DEFAULT_RESULTS, check_output, console, user_errors
from arena.core.files import write_json, write_text
from tournaments.competitions.roundrobin import load_report
from tournaments.reports.tables import head_to_head_table, report_to_dict, standing_row, standings_table
from tournaments.results.standings import Report
from tournaments.results.store import ResultStore


def print_report(report: Report) -> None:
    """Both tables, and one line per failed match."""
    console.print(standings_table(report))
    console.print(head_to_head_table(report))
    for match in report.failed:
        last_line = match.error.strip().splitlines()[-1] if match.error else ""
        console.print(
            f"[red]failed:[/] {match.right} (right) vs {match.left} (left): {last_line}",
            highlight=False,
            soft_wrap=True,
        )


def write_outputs(report: Report, json_path: Path | None, csv_path: Path | None) -> None:
    """``--json``: the whole report; ``--csv``: the standings, one row per player."""
    if json_path is not None:
        write_json(json_path, report_to_dict(report))
        console.print(f"report written to {json_path}", soft_wrap=True)
    if csv_path is not None:
        rows = [standing_row(rank, standing) for rank, standing in enumerate(report.standings, start=1)]
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
        write_text(csv_path, buffer.getvalue())
        console.print(f"standings written to {csv_path}", soft_wrap=True)


def results(
    db: Annotated[
        Path, typer.Argument(help="Results file written by `arena tournament` (default: arena-results.sqlite here).")
    ] = DEFAULT_RESULTS,
    tournament: Annotated[int | None, typer.Option(help="Which tournament of the file (default: the latest).")] = None,
    json_path: Annotated[Path | None, typer.Option("--json", help="Write the whole report as JSON here.")] = None,
    csv_path: Annotated[Path | None, typer.Option("--csv", help="Write the standings as CSV here.")] = None,
    overwrite: Annotated[bool, typer.Option(help="Replace existing --json/--csv files.")] = False,
) -> None:
    """Show a stored tournament's standings and head-to-head table again (the file is only read).

    Example: arena results league.db --csv standings.csv
    """
    check_output(json_path, overwrite)
    check_output(csv_path, overwrite)
    with user_errors():
        report = load_report(db, tournament)
        with ResultStore(db, readonly=True) as store:
            held = [str(stored.id) for stored in store.tournaments()]
    print_report(report)
    if len(held) > 1:
        console.print(f"{db} holds tournaments {', '.join(held)}; --tournament N shows another", soft_wrap=True)
    write_outputs(report, json_path, csv_path)
