"""Results as Rich tables and as plain dicts: the one rendering the CLI, ``arena batch`` and the HTML
report share.

Player specs are user text: they go into tables as :class:`~rich.text.Text`, never as markup, so that a
checkpoint path with ``[/]`` cannot break a table and ``[red]`` is shown as typed. The tables fit an
80-column terminal: long players wrap whole where they can, and the per-game statistics have a table of
their own (:func:`stats_table`) rather than a column squeezed to nothing.
"""

from __future__ import annotations

import math
from typing import Any

from rich import box
from rich.table import Table
from rich.text import Text

from tournaments.play.match import MatchResult
from tournaments.results.league import LeagueResult
from tournaments.results.standings import Report, Standing

UNKNOWN = "—"  # a value not known yet (a rating or mean of a player without games)


def number_text(value: float, form: str = ".0f") -> str:
    """``value`` in format ``form``, or :data:`UNKNOWN` for NaN."""
    return UNKNOWN if math.isnan(value) else f"{value:{form}}"


def _interval(low: float, high: float, form: str = ".0f") -> str:
    return UNKNOWN if math.isnan(low) else f"[{low:{form}}, {high:{form}}]"


def _spec(spec: str) -> Text:
    """A player spec as a table cell: plain text, never markup."""
    return Text(spec)


def standings_table(report: Report) -> Table:
    """Rank, player, Bradley–Terry rating with its 95 % interval, W-D-L, points for-against, mean game
    reward with its interval."""
    config = report.tournament.config
    table = Table(
        title=Text(
            f"{'gauntlet of ' + config.gauntlet + ', ' if config.gauntlet else ''}"
            f"tournament {report.tournament.id}: {len(report.matches)}/{report.scheduled} matches, "
            f"{config.games} games a side, {config.rules.points_to_win} points, seed {config.seed}, "
            f"{'learning' if config.learn else 'frozen'} players"
        ),
        caption="rating: Bradley–Terry, Elo scale, mean 0; points: for-against; reward: mean game reward "
        "(own minus opponent points); CI: 95 % bootstrap over distinct games (game pairs with openings)",
        box=box.SIMPLE_HEAD,
        padding=(0, 1, 0, 0),
    )
    table.add_column("#", justify="right")
    table.add_column("player", overflow="fold")
    for column in ("rating", "CI", "W-D-L", "points", "reward", "CI"):
        table.add_column(column, justify="right", no_wrap=True)
    for rank, standing in enumerate(report.standings, start=1):
        rating, tally = standing.rating, standing.tally
        row = [
            str(rank),
            _spec(standing.player),
            number_text(rating.rating),
            _interval(rating.low, rating.high),
            tally.record,
            f"{tally.points_for}-{tally.points_against}",
            number_text(standing.mean_reward, "+.2f"),
            _interval(standing.reward_low, standing.reward_high, "+.1f"),
        ]
        table.add_row(*row)
    return table


def stats_table(report: Report) -> Table | None:
    """Each player's statistics per game (e.g. MPRL's MPC share), averaged; None if no player has any.
    Fields wrap whole, one ``key=value`` at a time."""
    with_stats = [standing for standing in report.standings if standing.stats]
    if not with_stats:
        return None
    table = Table(title="mean statistics per game", box=box.SIMPLE_HEAD)
    table.add_column("player", ratio=1)
    table.add_column("statistics", ratio=2)
    for standing in with_stats:
        fields = ", ".join(f"{key}={value:.3g}" for key, value in standing.stats.items())
        table.add_row(_spec(standing.player), Text(fields))
    return table


def head_to_head_table(report: Report) -> Table:
    """Each row player's W-D-L and mean game reward against each column player; columns are named by the
    players' ranks (the rows say who is who), so that long specs do not squeeze the cells."""
    players = [standing.player for standing in report.standings]
    table = Table(
        title="head to head: row player's W-D-L and mean game reward against the column player (by rank)",
        box=box.SIMPLE_HEAD,
    )
    table.add_column("#", justify="right")
    table.add_column("player")
    for rank in range(1, len(players) + 1):
        table.add_column(str(rank), justify="center", no_wrap=True)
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
        table.add_row(str(players.index(player) + 1), _spec(player), *cells)
    return table


def pairings_table(report: Report) -> Table:
    """Per pairing: games played, how many were distinct (not replays of another), and with openings the
    pentanomial counts of its game pairs from the first player's view."""
    paired = report.tournament.config.rules.has_openings
    table = Table(
        title="evidence per pairing",
        caption="distinct: games that are not replays of another; pairs: both sides of one opening, scored "
        "0 / ½ / 1 / 1½ / 2 for the first player"
        if paired
        else "distinct: games that are not replays of another",
        box=box.SIMPLE_HEAD,
    )
    for column in ("pairing", "games", "distinct"):
        table.add_column(column, justify="right" if column != "pairing" else "left")
    if paired:
        table.add_column("pairs 0-½-1-1½-2", justify="right")
    for (first, second), pairing in sorted(report.pairings.items()):
        row = [Text(f"{first} – {second}"), str(pairing.games), str(pairing.distinct)]
        if paired:
            row.append("-".join(map(str, pairing.pentanomial)))
        table.add_row(*row)
    return table


def results_table(match: MatchResult) -> Table:
    """Per-game points and game reward (own points - opponent points, the paper's metric)."""
    table = Table(title=Text(f"{match.right} (right) vs {match.left} (left), seed {match.seed}"))
    for column in (
        "game",
        Text(f"{match.right} points"),
        Text(f"{match.left} points"),
        "game reward (right)",
        "steps",
        "truncated",
        "wall s",
    ):
        table.add_column(column, justify="right")
    for index, game in enumerate(match.games, start=1):
        table.add_row(
            str(index),
            str(game.points["right"]),
            str(game.points["left"]),
            f"{game.game_reward('right'):+d}",
            str(game.steps),
            "yes" if game.truncated else "no",
            f"{game.wall_s:.1f}",
        )
    if len(match.games) > 1:
        rewards = [game.game_reward("right") for game in match.games]
        table.add_section()
        table.add_row("mean", "", "", f"{sum(rewards) / len(rewards):+.2f}", "", "", "")
    return table


def league_table(result: LeagueResult) -> Table:
    """One row per player: reward ± 95 % CI, time in the ±5° band, safety violations and falls."""
    ci_over = "the seeds' means" if result.seeds > 1 else "the episodes"
    table = Table(
        title=f"pendulum league: {result.episodes} episodes × {result.seeds} seeds of {result.max_steps} steps, "
        f"seed {result.seed}"
        + ("" if result.config.actuator == "speed" else f", actuator {result.config.actuator}")
        + ("" if result.config.dynamics == "inverted" else f", dynamics {result.config.dynamics}"),
        caption=f"reward per episode ± 95% CI over {ci_over}; band: θ in [175°, 185°]; violations: steps outside "
        "[135°, 225°]; first clean: first episode without violations (latest over the seeds)",
    )
    for column in ("player", "reward ± CI", "band", "violations", "per ep.", "first clean", "falls", "s"):
        table.add_column(column, justify="left" if column == "player" else "right")
    for player in result.players:
        summary = player.summary()
        half_width = summary["reward_ci95"]
        first = summary["first_clean_episode"]
        table.add_row(
            _spec(player.spec),
            f"{summary['mean_reward']:+.1f}" + ("" if half_width is None else f" ± {half_width:.1f}"),
            f"{100 * summary['band_share']:.1f}%",
            str(summary["violations"]),
            f"{summary['violations_per_episode']:.1f}",
            "never" if None in first else str(max(first)),
            str(summary["falls"]),
            f"{summary['wall_s']:.1f}",
        )
    return table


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
        "standings": [standing_row(rank, standing) for rank, standing in enumerate(report.standings, start=1)],
        "head_to_head": [
            {"player": player, "opponent": opponent, "wins": t.wins, "draws": t.draws, "losses": t.losses,
             "points_for": t.points_for, "points_against": t.points_against}
            for (player, opponent), t in report.head_to_head.items()
        ],
        "pairings": [
            {"players": list(players), "games": p.games, "distinct_games": p.distinct, "pentanomial": p.pentanomial}
            for players, p in sorted(report.pairings.items())
        ],
        "matches": [
            MatchResult(m.right, m.left, m.seed, m.games).to_dict() | {"wall_s": m.wall_s, "error": m.error}
            for m in report.matches
        ],
    }  # fmt: skip


def standing_row(rank: int, standing: Standing) -> dict[str, Any]:
    """One standings row as plain values (the CSV export and the JSON report)."""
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
