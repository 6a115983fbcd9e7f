"""``arena results FILE``: the standings and head-to-head table of a stored tournament, again."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Annotated, Any

import typer
from rich import box
from rich.table import Table

from arena.commands.common import check_output, console, user_errors, write_json, write_text
from tournaments.match import MatchResult
from tournaments.store import ResultStore
from tournaments.tournament import Report, Standing, load_report


def _interval(low: float, high: float, form: str = ".0f") -> str:
    return "-" if math.isnan(low) else f"[{low:{form}}, {high:{form}}]"


def standings_table(report: Report) -> Table:
    """Rank, player, Bradley–Terry rating with its 95 % interval, W-D-L, points, mean game reward."""
    config = report.tournament.config
    table = Table(
        title=f"tournament {report.tournament.id}: {len(report.matches)}/{report.scheduled} matches, "
        f"{config.games} games a side, {config.points_to_win} points, seed {config.seed}, "
        f"{'learning' if config.learn else 'frozen'} players",
        caption="rating: Bradley–Terry, Elo scale, mean 0; for/against: points; reward: mean game reward "
        "(own minus opponent points); CI: 95 % bootstrap over games",
        box=box.SIMPLE_HEAD,
        padding=(0, 1, 0, 0),
    )
    table.add_column("#", justify="right")
    table.add_column("player", overflow="fold")
    for column in ("rating", "CI", "W-D-L", "for", "against", "reward", "CI"):
        table.add_column(column, justify="right", no_wrap=True)
    with_stats = any(standing.stats for standing in report.standings)
    if with_stats:
        table.add_column("mean stats per game")
    for rank, standing in enumerate(report.standings, start=1):
        rating, tally = standing.rating, standing.tally
        row = [
            str(rank),
            standing.player,
            "-" if math.isnan(rating.rating) else f"{rating.rating:.0f}",
            _interval(rating.low, rating.high),
            tally.record,
            str(tally.points_for),
            str(tally.points_against),
            "-" if math.isnan(standing.mean_reward) else f"{standing.mean_reward:+.2f}",
            _interval(standing.reward_low, standing.reward_high, "+.1f"),
        ]
        if with_stats:
            row.append(", ".join(f"{key}={value:.3g}" for key, value in standing.stats.items()))
        table.add_row(*row)
    return table


def head_to_head_table(report: Report) -> Table:
    """Each row player's W-D-L and mean game reward against each column player."""
    players = [standing.player for standing in report.standings]
    table = Table(
        title="head to head: row player's W-D-L and mean game reward against the column player", box=box.SIMPLE_HEAD
    )
    table.add_column("")
    for player in players:
        table.add_column(player, justify="center")
    for player in players:
        cells = []
        for opponent in players:
            pair = report.head_to_head.get((player, opponent))
            if pair is None:
                cells.append("")
            elif not pair.rewards:
                cells.append("-")
            else:
                cells.append(f"{pair.record} ({sum(pair.rewards) / len(pair.rewards):+.1f})")
        table.add_row(player, *cells)
    return table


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


def _finite(value: float) -> float | None:
    return None if math.isnan(value) else value


def report_to_dict(report: Report) -> dict[str, Any]:
    """The report as JSON: tournament row, standings, head-to-head, and every match with its games."""
    tournament = report.tournament
    return {
        "tournament": {
            "id": tournament.id,
            "config": tournament.config.to_dict(),
            "config_hash": tournament.config_hash,
            "started_at": tournament.started_at,
            "arena_version": tournament.arena_version,
            "matches_scheduled": report.scheduled,
            "matches_finished": len(report.matches),
        },
        "standings": [_standing_row(rank, standing) for rank, standing in enumerate(report.standings, start=1)],
        "head_to_head": [
            {"player": player, "opponent": opponent, "wins": t.wins, "draws": t.draws, "losses": t.losses,
             "points_for": t.points_for, "points_against": t.points_against}
            for (player, opponent), t in report.head_to_head.items()
        ],
        "matches": [
            MatchResult(m.right, m.left, m.seed, m.games).to_dict() | {"wall_s": m.wall_s, "error": m.error}
            for m in report.matches
        ],
    }  # fmt: skip


def _standing_row(rank: int, standing: Standing) -> dict[str, Any]:
    tally = standing.tally
    return {
        "rank": rank,
        "player": standing.player,
        "rating": _finite(standing.rating.rating),
        "rating_low": _finite(standing.rating.low),
        "rating_high": _finite(standing.rating.high),
        "wins": tally.wins,
        "draws": tally.draws,
        "losses": tally.losses,
        "points_for": tally.points_for,
        "points_against": tally.points_against,
        "mean_game_reward": _finite(standing.mean_reward),
        "mean_game_reward_low": _finite(standing.reward_low),
        "mean_game_reward_high": _finite(standing.reward_high),
    }


def write_outputs(report: Report, json_path: Path | None, csv_path: Path | None) -> None:
    """``--json``: the whole report; ``--csv``: the standings, one row per player."""
    if json_path is not None:
        write_json(json_path, report_to_dict(report))
        console.print(f"report written to {json_path}", soft_wrap=True)
    if csv_path is not None:
        rows = [_standing_row(rank, standing) for rank, standing in enumerate(report.standings, start=1)]
        buffer = io.StringIO()
        writer = csv.DictWriter(buffer, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
        write_text(csv_path, buffer.getvalue())
        console.print(f"standings written to {csv_path}", soft_wrap=True)


def results(
    db: Annotated[Path, typer.Argument(help="Results file written by `arena tournament --db`.")],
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
