"""Learning-curve figures (matplotlib, Agg backend: no display needed)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy import stats


def mean_band(runs: np.ndarray, level: float = 0.95) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-episode mean of ``runs`` (seeds × episodes) and its Student-t confidence band (the mean
    alone, band of zero width, for a single seed)."""
    mean = runs.mean(axis=0)
    if len(runs) < 2:
        return mean, mean, mean
    half = stats.t.ppf(0.5 + level / 2, len(runs) - 1) * runs.std(axis=0, ddof=1) / np.sqrt(len(runs))
    return mean, mean - half, mean + half


def plot_curves(path: Path, panels: Mapping[str, Mapping[str, Sequence[Sequence[float]]]], title: str = "") -> None:
    """One panel per key of ``panels``; in each, one line per label with its 95 % band over seeds."""
    figure, axes = plt.subplots(1, len(panels), figsize=(5.5 * len(panels), 4), squeeze=False, sharey=True)
    for axis, (panel, curves) in zip(axes[0], panels.items(), strict=True):
        for label, runs in curves.items():
            data = np.asarray(runs, dtype=float)
            episodes = np.arange(1, data.shape[1] + 1)
            mean, low, high = mean_band(data)
            axis.plot(episodes, mean, label=f"{label} (n={len(data)})")
            axis.fill_between(episodes, low, high, alpha=0.25)
        axis.axhline(0, color="grey", linewidth=0.5)
        axis.set(title=panel, xlabel="episode", ylabel="game reward", ylim=(-21.5, 21.5))
        axis.legend(fontsize="small")
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)
