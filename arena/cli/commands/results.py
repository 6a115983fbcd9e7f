"""``arena results FILE``: the standings and head-to-head table of a stored tournament, again."""

from __future__ import annotations

import csv
import io
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.markup import escape

from arena.cli.commands.common import (
    DEFAULT_RESULTS,
    STDOUT,
    JsonOption,
    OverwriteOption,
    check_distinct,
    check_output,
    console,
    option_group,
    printable,
    reserve_stdout,
    user_errors,
    write_json_output,
    write_stdout,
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
        console.print(
            f"[red]failed:[/] {escape(printable(f'{match.right} (right) vs {match.left} (left): {match.cause}'))}",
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
            write_stdout(buffer.getvalue())
            return
        with user_errors():
            write_text(csv_path, buffer.getvalue())
        console.print(f"standings written to {escape(str(csv_path))}", soft_wrap=True, highlight=False)


def results_files(results_file: Path, named: str) -> dict[str, Path]:
    """The results file (``named``: its option or name) and the files kept beside it
    (:func:`~tournaments.results.database.companions`), as :func:`~arena.cli.commands.common.check_distinct`
    takes them: no output may be one of them."""
    from tournaments.results.database import companions

    return {named: results_file} | {f"{named}'s {path.name}": path for path in companions(results_file)}


@dataclass(frozen=True)
class ReportOutputs:
    """What a command shows and writes of a tournament's report beside its tables: each player's statistics
    per game with ``stats``, the whole report as JSON to ``json_path`` and the standings as CSV to
    ``csv_path`` (:data:`~arena.cli.commands.common.STDOUT`: standard output), replacing files only with
    ``overwrite``."""

    json_path: Path | None
    csv_path: Path | None
    overwrite: bool
    stats: bool

    def check(self, results_file: Path, named: str) -> None:
        """Refuse outputs that cannot be written, or that are the results file (``named``: its option or
        name), one of the files kept beside it, or each other; status lines then leave standard output to an
        output that goes there."""
        check_output(self.json_path, self.overwrite, stdout=True)
        check_output(self.csv_path, self.overwrite, stdout=True)
        check_distinct({**results_files(results_file, named), "--json": self.json_path, "--csv": self.csv_path})
        reserve_stdout(self.json_path, self.csv_path)

    def print(self, report: Report) -> None:
        print_report(report, self.stats)

    def write(self, report: Report) -> None:
        write_outputs(report, self.json_path, self.csv_path)


def report_options(command: Callable[..., Any]) -> Callable[..., Any]:
    """The command's ``outputs: ReportOutputs`` parameter given as the options ``--json``, ``--csv``,
    ``--overwrite`` and ``--stats`` (:func:`~arena.cli.commands.common.option_group`)."""
    options = {
        "json_path": (JsonOption, None),
        "csv_path": (Annotated[Path | None, typer.Option("--csv", help="Write the standings as CSV here.")], None),
        "overwrite": (OverwriteOption, False),
        "stats": (Annotated[bool, typer.Option(help=STATS_HELP)], False),
    }  # fmt: skip
    return option_group("outputs", options, lambda given: ReportOutputs(**given))(command)


@report_options
def results(
    db: Annotated[
        Path, typer.Argument(help="Results file written by `arena tournament` (default: arena-results.sqlite here).")
    ] = DEFAULT_RESULTS,
    tournament: Annotated[int | None, typer.Option(help="Which tournament of the file (default: the latest).")] = None,
    *,
    outputs: ReportOutputs,
) -> None:
    """Show a stored tournament's standings and head-to-head table again (the file is only read).

    Example: arena results league.db --csv standings.csv
    """
    from tournaments.competitions.roundrobin import load_report
    from tournaments.results.store import ResultStore

    outputs.check(db, "the results file")
    with user_errors():
        report = load_report(db, tournament)
        with ResultStore(db, readonly=True) as store:
            held = [str(stored.id) for stored in store.tournaments()]
    outputs.print(report)
    if len(held) > 1:
        console.print(
            f"{db} holds tournaments {listed(held)}; --tournament N shows another", soft_wrap=True, markup=False
        )
    outputs.write(report)
