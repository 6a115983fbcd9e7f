"""Bradley–Terry ratings of the players of a tournament, with bootstrap 95 % confidence intervals.

Model: player ``i`` beats player ``j`` in a game with probability ``1 / (1 + exp(r_j - r_i))``. The
strengths ``r`` maximise the likelihood of every game of the tournament (``scipy.optimize.minimize``,
trust-exact with the exact gradient and Hessian) under a weak normal prior ``r ~ N(0, PRIOR_SD²)``, which keeps a
player who won (or lost) every game at a finite rating and makes the fit unique; the ratings then
sum to zero. They are reported on the Elo scale (``400 log10`` of the odds): a player rated 200
above another is expected to score 76 % against it.

Each game counts once, scored by its points: a win 1, a loss 0, and a draw ½ for each side. A game
always has a winner unless the step cap truncated it level; a truncated game counts by the points
at the cap (3-2 is a win, 2-2 a draw).

The confidence interval of each rating is the 2.5-97.5 % percentile interval of the refitted ratings
over units of independent evidence (distinct games, or game pairs) resampled with replacement
(``scipy.stats.bootstrap``, seeded: the same games give the same intervals). It says how sure the order
is given these games, relative to the field's mean.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize
from scipy.special import expit
from scipy.stats import bootstrap

from tournaments.results.statistics import seeded_rng

ELO_PER_LOGIT = 400 / np.log(10)
PRIOR_SD = 1000 / ELO_PER_LOGIT  # 1000 Elo points: weak next to any real difference in play
RESAMPLES = 1000
CONFIDENCE = 0.95


@dataclass(frozen=True)
class Outcome:
    """One game between two players: ``score`` is the first player's (1 win, ½ draw, 0 loss)."""

    first: str
    second: str
    score: float


@dataclass(frozen=True)
class Rating:
    """A player's rating on the Elo scale and its 95 % confidence interval (NaN for a player without
    games; the interval is NaN when the whole tournament has fewer than 2 games)."""

    rating: float
    low: float
    high: float


def fit_strengths(
    first: np.ndarray, second: np.ndarray, score: np.ndarray, players: int, start: np.ndarray | None = None
) -> np.ndarray:
    """Bradley–Terry strengths (logits) of ``players`` players from games given as index arrays;
    ``start`` is where the optimiser starts (zeros by default)."""
    precision = 1 / PRIOR_SD**2

    def loss(strength: np.ndarray) -> tuple[float, np.ndarray]:
        difference = strength[first] - strength[second]
        value = score @ np.logaddexp(0, -difference) + (1 - score) @ np.logaddexp(0, difference)
        slope = expit(difference) - score  # d(loss) / d(difference) for each game
        gradient = np.bincount(first, slope, players) - np.bincount(second, slope, players)
        return value + precision * strength @ strength / 2, gradient + precision * strength

    def hessian(strength: np.ndarray) -> np.ndarray:
        probability = expit(strength[first] - strength[second])
        between = np.zeros((players, players))
        np.add.at(between, (first, second), probability * (1 - probability))
        between += between.T
        return np.diag(between.sum(axis=1)) - between + precision * np.eye(players)

    start = np.zeros(players) if start is None else start
    return minimize(loss, start, jac=True, hess=hessian, method="trust-exact").x


def bradley_terry(
    players: list[str], outcomes: list[Outcome], seed: int = 0, units: list[int] | None = None
) -> dict[str, Rating]:
    """Each player's rating with its bootstrap confidence interval (``seed`` seeds the resampling).
    ``units[i]`` is the unit of independent evidence outcome ``i`` belongs to (a game pair); the bootstrap
    resamples units, never single games of one (by default every game is its own unit)."""
    index = {player: i for i, player in enumerate(players)}
    first = np.array([index[o.first] for o in outcomes], dtype=int)
    second = np.array([index[o.second] for o in outcomes], dtype=int)
    score = np.array([o.score for o in outcomes], dtype=float)
    unit_of = np.arange(len(outcomes)) if units is None else np.asarray(units, dtype=int)
    # the games of each unit (units in sorted order, a unit's games in theirs), as one array and where each starts
    _, position = np.unique(unit_of, return_inverse=True)
    grouped = np.argsort(position, kind="stable")
    sizes = np.bincount(position)
    starts = np.cumsum(sizes) - sizes

    estimate = fit_strengths(first, second, score, len(players))

    def ratings(resampled: np.ndarray) -> np.ndarray:  # a resample's fit starts from the full one's
        taken = sizes[resampled]  # the resampled units' games, one unit after the other
        ends = np.cumsum(taken)
        games = grouped[np.arange(ends[-1]) + np.repeat(starts[resampled] - (ends - taken), taken)]
        return ELO_PER_LOGIT * fit_strengths(first[games], second[games], score[games], len(players), estimate)

    low = high = np.full(len(players), np.nan)
    if len(sizes) >= 2:
        interval = bootstrap(
            (np.arange(len(sizes)),),
            ratings,
            vectorized=False,
            n_resamples=RESAMPLES,
            confidence_level=CONFIDENCE,
            method="percentile",
            rng=seeded_rng(seed),
        ).confidence_interval
        low, high = interval.low, interval.high
    rating = np.where(np.isin(np.arange(len(players)), [*first, *second]), ELO_PER_LOGIT * estimate, np.nan)
    return {player: Rating(float(rating[i]), float(low[i]), float(high[i])) for player, i in index.items()}
