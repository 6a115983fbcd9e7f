"""Learning curves: the game reward (own points − opponent points) of a learner game after game,

* over seeds (:func:`learning_curves_figure`): the mean of every variant's runs with its 95 % band
  (:func:`~tournaments.results.statistics.mean_band`), one panel per group of variants (the paper's Figures 3 and 4);
* of one training run (:func:`training_curve_figure`): its training games and its evaluations.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Literal, Protocol

import numpy as np

from tournaments.reports.figures.style import new_figure, to_png
from tournaments.results.statistics import mean_band

GAME_REWARD = "game reward (own − opponent points)"
PONG_REWARDS = (-21.5, 21.5)  # a game to 21 ends between −21 and +21


def learning_curves_figure(panels: Mapping[str, Mapping[str, Sequence[Sequence[float]]]], title: str = "") -> bytes:
    """One panel per key of ``panels``; in each, one line per label (the mean of its runs, each a game
    reward per episode) with its 95 % band over seeds."""
    figure = new_figure(5.5 * len(panels), 4)
    axes = figure.subplots(1, len(panels), squeeze=False, sharey=True)
    for axis, (panel, curves) in zip(axes[0], panels.items(), strict=True):
        for label, runs in curves.items():
            data = np.asarray(runs, dtype=float)
            episodes = np.arange(1, data.shape[1] + 1)
            mean, low, high = mean_band(data)
            axis.plot(episodes, mean, label=f"{label} (n={len(data)})")
            axis.fill_between(episodes, low, high, alpha=0.25)
        axis.axhline(0, color="grey", linewidth=0.5)
        axis.set(title=panel, xlabel="episode", ylabel=GAME_REWARD, ylim=PONG_REWARDS)
        axis.legend(fontsize="small")
    if title:
        figure.suptitle(title)
    return to_png(figure)


class TrainingPoint(Protocol):
    """One point of a training run's curve: a training game (``kind`` "train") or an evaluation of the
    greedy policy ("eval"); it also has the attribute :func:`training_curve_figure` puts on x."""

    @property
    def kind(self) -> str: ...

    @property
    def game_reward(self) -> float: ...


KINDS = (("train", ".", "training game (epsilon-greedy)"), ("eval", "o-", "greedy evaluation"))


def training_curve_figure(
    curve: Sequence[TrainingPoint], x: Literal["step", "episode"] = "step", title: str = "learning curve"
) -> bytes:
    """The game reward of every training game and every evaluation of one run, against the env steps
    (``x="step"``) or the training games (``x="episode"``) so far."""
    figure = new_figure(8, 4.5)
    axes = figure.subplots()
    for kind, style, label in KINDS:
        chosen = [point for point in curve if point.kind == kind]
        axes.plot([getattr(p, x) for p in chosen], [p.game_reward for p in chosen], style, label=label, alpha=0.7)
    axes.set(xlabel="env steps" if x == "step" else "episode", ylabel=GAME_REWARD, title=title)
    axes.axhline(0, color="grey", linewidth=0.5)
    axes.legend()
    return to_png(figure)
