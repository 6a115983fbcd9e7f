"""``arena results FILE``: the standings and head-to-head table of a stored tournament, again."""

from __future__ import annotations

import csv
import io
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.markup import escape

from arena.cli.commands.common import (
    DEFAULT_RESULTS,
    STDOUT,
    check_distinct,
    check_output,
    console,
    reserve_stdout,
    user_errors,
    write_json_output,
)
from arena.core.errors import listed
from arena.core.files import write_text

if TYPE_CHECKING:
    from tournaments.results.standings import Report

STATS_HELP = "Also show each player's statistics per game (e.g. MPRL's MPC share), averaged."


def print_report(report: Report, stats: bool = False) -> None:
    """The tables (with ``stats`` the players' mean statistics per game too), and one line per failed match."""
    from tournaments.reports.tables import head_to_head_table, pairings_table, standings_table, stats_table

    console.print(standings_table(report))
    per_game = stats_table(report) if stats else None
    if per_game is not None:
        console.print(per_game)
    console.print(head_to_head_table(report))
    console.print(pairings_table(report))
    for match in report.failed:
        last_line = match.error.strip().splitlines()[-1] if match.error else ""
        console.print(
            f"[red]failed:[/] {escape(f'{match.right} (right) vs {match.left} (left): {last_line}')}",
            highlight=False,
            soft_wrap=True,
        )


def write_outputs(report: Report, json_path: Path | None, csv_path: Path | None) -> None:
    """``--json``: the whole report; ``--csv``: the standings, one row per player (either to stdout for
    ``-``)."""
    from tournaments.reports.tables import report_to_dict, standing_row

    write_json_output(json_path, report_to_dict(report), "report")
    if csv_path is not None:
        rows = [standing_row(rank, standing) for rank, standing in enumerate(report.standings, start=1)]
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
        if csv_path == STDOUT:
            sys.stdout.write(buffer.getvalue())
            return
        with user_errors():
            write_text(csv_path, buffer.getvalue())
        console.print(f"standings written to {escape(str(csv_path))}", soft_wrap=True, highlight=False)


def results(
    db: Annotated[
        Path, typer.Argument(help="Results file written by `arena tournament` (default: arena-results.sqlite here).")
    ] = DEFAULT_RESULTS,
    tournament: Annotated[int | None, typer.Option(help="Which tournament of the file (default: the latest).")] = None,
    json_path: Annotated[Path | None, typer.Option("--json", help="Write the whole report as JSON here.")] = None,
    csv_path: Annotated[Path | None, typer.Option("--csv", help="Write the standings as CSV here.")] = None,
    overwrite: Annotated[bool, typer.Option(help="Replace existing --json/--csv files.")] = False,
    stats: Annotated[bool, typer.Option(help=STATS_HELP)] = False,
) -> None:
    """Show a stored tournament's standings and head-to-head table again (the file is only read).

    Example: arena results league.db --csv standings.csv
    """
    from tournaments.competitions.roundrobin import load_report
    from tournaments.results.store import ResultStore

    check_output(json_path, overwrite, stdout=True)
    check_output(csv_path, overwrite, stdout=True)
    check_distinct({"the results file": db, "--json": json_path, "--csv": csv_path})
    reserve_stdout(json_path, csv_path)
    with user_errors():
        report = load_report(db, tournament)
        with ResultStore(db, readonly=True) as store:
            held = [str(stored.id) for stored in store.tournaments()]
    print_report(report, stats)
    if len(held) > 1:
        console.print(
            f"{db} holds tournaments {listed(held)}; --tournament N shows another", soft_wrap=True, markup=False
        )
    write_outputs(report, json_path, csv_path)
