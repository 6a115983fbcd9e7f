"""The pendulum league's figures:

* ``theta.png`` (:func:`theta_figure`): θ against time over the first run's episodes back to back, one
  panel per player, with the safety limits at 135° and 225° (the paper's Fig. 6, MPRL against Q-L);
* ``violations.png`` (:func:`violations_figure`): safety violations per episode, the mean over the
  runs, one line per player.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.ticker import MaxNLocator

from arena.core.files import write_bytes
from arena.worlds.pendulum.physics import DT, REWARD_BAND, SAFE_BAND
from tournaments.reports.figures.style import new_figure, to_png
from tournaments.results.league import LeagueResult

PLOT_NAMES = ("theta.png", "violations.png")


def theta_figure(result: LeagueResult) -> bytes:
    """θ against time for every player (Fig. 6)."""
    figure = new_figure(10, 2.4 * len(result.players))
    axes = figure.subplots(len(result.players), 1, squeeze=False)
    for axis, player in zip(axes[:, 0], result.players, strict=True):
        time = np.arange(len(player.theta)) * DT
        axis.plot(time, player.theta, linewidth=0.6, label="θ")
        axis.axhspan(*REWARD_BAND, color="tab:green", alpha=0.15, label="reward band")
        for limit in SAFE_BAND:
            axis.axhline(limit, color="tab:red", linestyle="--", linewidth=1)
        axis.set_ylim(85, 275)
        axis.set_ylabel("θ (°)")
        first_run = player.runs[0]
        violations, falls = sum(e.violations for e in first_run), sum(e.falls for e in first_run)
        axis.set_title(f"{player.spec} (run 1): {violations} safety violations, {falls} falls", fontsize=10)
    axes[-1, 0].set_xlabel(f"time (s), {result.episodes} episodes of {result.max_steps * DT:g} s back to back")
    return to_png(figure)


def violations_figure(result: LeagueResult) -> bytes:
    """Mean safety violations per episode over the runs, one line per player."""
    figure = new_figure(8, 4)
    axis = figure.subplots()
    episodes = np.arange(1, result.episodes + 1)
    for player in result.players:
        counts = np.array([[e.violations for e in run] for run in player.runs], dtype=float)
        axis.plot(episodes, counts.mean(axis=0), marker="o", markersize=3, label=player.spec)
    axis.xaxis.set_major_locator(MaxNLocator(integer=True))
    axis.set_xlabel("episode")
    axis.set_ylabel(f"safety violations (mean of {result.seeds} runs)")
    axis.set_title("steps with θ outside [135°, 225°] per episode")
    axis.legend()
    return to_png(figure)


def write_plots(result: LeagueResult, directory: Path) -> list[Path]:
    """Both figures into ``directory`` (which must exist), each written atomically; returns their paths."""
    paths = [directory / name for name in PLOT_NAMES]
    for path, png in zip(paths, (theta_figure(result), violations_figure(result)), strict=True):
        write_bytes(path, png)
    return paths
