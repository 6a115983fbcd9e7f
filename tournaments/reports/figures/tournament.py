"""The figures of a tournament and a match (``arena batch``'s report): ratings with their intervals, the
head-to-head matrix, and the game reward of a match game by game (its learning curve when players learn)."""

from __future__ import annotations

import math

import numpy as np

from tournaments.play.match import MatchResult
from tournaments.reports.figures.style import new_figure, to_png
from tournaments.results.standings import Report


def ratings_figure(report: Report) -> bytes:
    """Each player's Bradley–Terry rating (Elo scale) with its 95 % bootstrap interval, best on top."""
    standings = report.standings[::-1]
    figure = new_figure(6, 0.5 * len(standings) + 1.2)
    axes = figure.subplots()
    ratings = np.array([s.rating.rating for s in standings])
    low = np.array([s.rating.low for s in standings])
    high = np.array([s.rating.high for s in standings])
    known = ~(np.isnan(low) | np.isnan(high))
    errors = np.where(known, [ratings - low, high - ratings], 0.0)
    axes.errorbar(ratings, range(len(standings)), xerr=errors, fmt="o", capsize=4)
    axes.set_yticks(range(len(standings)), [s.player for s in standings])
    axes.axvline(0.0, color="grey", linewidth=0.8)
    axes.set_xlabel("rating (Bradley–Terry, Elo scale) with 95 % interval")
    return to_png(figure)


def head_to_head_figure(report: Report) -> bytes:
    """Row player's mean game reward (own minus opponent points) against the column player."""
    players = [standing.player for standing in report.standings]
    matrix = np.full((len(players), len(players)), np.nan)
    for i, player in enumerate(players):
        for j, opponent in enumerate(players):
            pair = report.head_to_head.get((player, opponent))
            if pair is not None and pair.rewards:
                matrix[i, j] = float(np.mean(pair.rewards))
    size = 1.1 * len(players) + 2
    figure = new_figure(size, size * 0.8)
    axes = figure.subplots()
    limit = max(1.0, float(np.nanmax(np.abs(matrix)))) if not np.isnan(matrix).all() else 1.0
    image = axes.imshow(matrix, cmap="RdBu", vmin=-limit, vmax=limit)
    for i in range(len(players)):
        for j in range(len(players)):
            if not math.isnan(matrix[i, j]):
                axes.text(j, i, f"{matrix[i, j]:+.1f}", ha="center", va="center")
    axes.set_xticks(range(len(players)), players, rotation=30, ha="right")
    axes.set_yticks(range(len(players)), players)
    axes.set_xlabel("opponent")
    figure.colorbar(image, ax=axes, label="mean game reward of the row player")
    return to_png(figure)


def game_rewards_figure(match: MatchResult, learning: bool) -> bytes:
    """The right player's game reward in each game of a match, and its running mean."""
    rewards = np.array([game.game_reward("right") for game in match.games], dtype=float)
    games = np.arange(1, len(rewards) + 1)
    figure = new_figure(6, 3.2)
    axes = figure.subplots()
    axes.plot(games, rewards, "o", label="game reward")
    axes.plot(games, np.cumsum(rewards) / games, "-", label="running mean")
    axes.axhline(0.0, color="grey", linewidth=0.8)
    axes.set_xlabel("game")
    axes.set_ylabel(f"{match.right}'s game reward")
    axes.set_title(f"{'learning curve: ' if learning else ''}{match.right} (right) vs {match.left} (left)")
    axes.legend()
    return to_png(figure)
