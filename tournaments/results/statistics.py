"""Confidence intervals of means, for results of any kind."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats
from scipy.stats import bootstrap

CONFIDENCE = 0.95
RESAMPLES = 1000


def mean_ci95(values: list[float]) -> tuple[float, float | None]:
    """The mean and the half-width of its 95 % Student-t confidence interval (None for one value)."""
    mean = float(np.mean(values))
    if len(values) < 2:
        return mean, None
    half_width = stats.t.ppf(0.975, len(values) - 1) * float(np.std(values, ddof=1)) / math.sqrt(len(values))
    return mean, float(half_width)


def t_half_width(variance: float, n: int) -> float:
    """The half-width of the 95 % Student-t interval of a mean of ``n`` ≥ 2 values of sample ``variance``."""
    return float(stats.t.ppf(0.975, n - 1)) * math.sqrt(variance / n)


def mean_band(runs: np.ndarray, level: float = CONFIDENCE) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per-episode mean of ``runs`` (seeds × episodes) and its Student-t confidence band (the mean
    alone, band of zero width, for a single seed)."""
    mean = runs.mean(axis=0)
    if len(runs) < 2:
        return mean, mean, mean
    half = stats.t.ppf(0.5 + level / 2, len(runs) - 1) * runs.std(axis=0, ddof=1) / np.sqrt(len(runs))
    return mean, mean - half, mean + half


def seeded_rng(seed: int) -> np.random.Generator:
    """The generator of a run's resampling, for any seed the CLI takes: numpy refuses negative seeds, so seed
    ``-n`` draws from the entropy ``(n, 1)``, which no seed ``0 ≤ s < 2**32`` shares; a seed ``≥ 0`` is numpy's own."""
    return np.random.default_rng(seed if seed >= 0 else [-seed, 1])


def bootstrap_mean_interval(values: list[int] | list[float], seed: int) -> tuple[float, float]:
    """The 95 % percentile bootstrap interval of the mean (NaN with fewer than two values), seeded."""
    if len(values) < 2:
        return np.nan, np.nan
    interval = bootstrap(
        (np.array(values, dtype=float),),
        np.mean,
        n_resamples=RESAMPLES,
        confidence_level=CONFIDENCE,
        method="percentile",
        rng=seeded_rng(seed),
    ).confidence_interval
    return float(interval.low), float(interval.high)
