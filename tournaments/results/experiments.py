"""The analysis of an experiment's runs (:mod:`tournaments.competitions.experiments`): each run's rows, one
per training game, the game rewards per panel and label that a figure draws, per-variant summaries, and
paired contrasts of each variant with a baseline over the seeds."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tournaments.results.records import CurvePoint
from tournaments.results.statistics import mean_ci95


@dataclass(frozen=True)
class Variant:
    """One curve of a figure: which panel, its legend label and the agent spec."""

    panel: str
    label: str
    spec: str


@dataclass(frozen=True)
class RunResult:
    variant: Variant
    seed: int
    rows: list[dict[str, object]]

    @property
    def rewards(self) -> list[int]:
        return [int(float(row["game_reward"])) for row in self.rows]  # a CSV holds them as 19.0


def episode_rows(spec: str, seed: int, curve: list[CurvePoint]) -> list[dict[str, object]]:
    """A run's CSV rows (without panel and label), one per training game of its curve."""
    return [
        {
            "spec": spec,
            "seed": seed,
            "episode": e.episode,
            "game_reward": e.game_reward,
            "steps": e.steps,
            "truncated": int(e.truncated),
            "wall_s": round(e.wall_s, 3),
            "mpc_share": round(e.stats.get("mpc_share", float("nan")), 4),
            "ql_in_shaped_share": round(e.stats.get("ql_in_shaped_share", float("nan")), 4),
            "q_states": int(e.stats.get("q_states", 0)),
            "q_table_mb": round(e.stats.get("q_table_mb", 0.0), 3),
        }
        for e in curve
        if e.kind == "train"
    ]


def curve_panels(results: list[RunResult]) -> dict[str, dict[str, list[list[int]]]]:
    """The runs' game rewards per panel and label, one list per seed: what
    :func:`tournaments.reports.figures.curves.learning_curves_figure` draws."""
    panels: dict[str, dict[str, list[list[int]]]] = {}
    for result in results:
        panels.setdefault(result.variant.panel, {}).setdefault(result.variant.label, []).append(result.rewards)
    return panels


@dataclass(frozen=True)
class Summary:
    """What the summary table shows of one variant, over its seeds."""

    label: str
    seeds: int
    late_mean: list[float]  # per seed: mean game reward over the second half (episodes 26-50 of 50)
    from_11_mean: list[float]  # per seed: mean game reward from episode 11 on
    losses_after_5: list[int]  # per seed: games lost after episode 5
    truncated: list[int]  # per seed: games cut by the step cap
    minutes: list[float]  # per seed: wall-clock minutes of the whole run
    q_table_mb: list[float]  # per seed: Q-table memory after the last episode
    mpc_share: list[float]  # per seed: mean share of steps MPC controlled (nan for players without MPC)
    ql_in_shaped: list[float]  # per seed: mean share of Q-L's decisions in states r̄/r̲ had updated (MPRL)
    mean_all: float


def _mean_of(run: RunResult, field: str) -> float:
    """The mean of a per-episode share over a run; nan where its rows lack the field."""
    return float(np.mean([float(row.get(field, "nan")) for row in run.rows]))


def summarise(results: list[RunResult]) -> list[Summary]:
    """One summary per label; a spec drawn in two panels under one label (the ablation's MPRL) counts its
    run of each seed once."""
    by_label: dict[str, dict[tuple[str, int], RunResult]] = {}
    for result in results:
        by_label.setdefault(result.variant.label, {}).setdefault((result.variant.spec, result.seed), result)
    summaries = []
    for label, keyed in by_label.items():
        runs = list(keyed.values())
        rewards = [np.array(run.rewards) for run in runs]
        half = len(rewards[0]) // 2
        summaries.append(
            Summary(
                label=label,
                seeds=len(runs),
                late_mean=[float(r[half:].mean()) for r in rewards],
                from_11_mean=[float(r[10:].mean()) if len(r) > 10 else float("nan") for r in rewards],
                losses_after_5=[int((r[5:] < 0).sum()) for r in rewards],
                truncated=[sum(int(row["truncated"]) for row in run.rows) for run in runs],
                minutes=[sum(float(row["wall_s"]) for row in run.rows) / 60 for run in runs],
                q_table_mb=[float(run.rows[-1]["q_table_mb"]) for run in runs],
                mpc_share=[_mean_of(run, "mpc_share") for run in runs],
                ql_in_shaped=[_mean_of(run, "ql_in_shaped_share") for run in runs],
                mean_all=float(np.mean([r.mean() for r in rewards])),
            )
        )
    return summaries


Interval = tuple[float, float]


@dataclass(frozen=True)
class Contrast:
    """One variant against an experiment's baseline: per seed, the mean game reward over the second half of
    the run (episodes 26-50 of 50), and its paired difference to the baseline's on the same seed (the
    same games: seed ``s`` plays ``derive_seed(s, episode)``), each with its 95 % Student-t interval over
    the seeds (None with fewer than two); no difference where the baseline did not run."""

    label: str
    spec: str
    seeds: list[int]
    late_mean: list[float]
    mean: float
    ci95: Interval | None
    difference: list[float]
    difference_mean: float | None
    difference_ci95: Interval | None

    @property
    def excludes_zero(self) -> bool | None:
        """Whether the difference's interval excludes 0 (None without an interval)."""
        if self.difference_ci95 is None:
            return None
        low, high = self.difference_ci95
        return bool(low > 0 or high < 0)


def _interval(values: list[float]) -> tuple[float, Interval | None]:
    """The mean of ``values`` and its 95 % Student-t interval (None for one value)."""
    mean, half = mean_ci95(values)
    return mean, None if half is None else (mean - half, mean + half)


def paired_contrasts(results: list[RunResult], baseline: str) -> list[Contrast]:
    """One :class:`Contrast` per spec of ``results`` (in their order, labelled as first drawn) against the
    runs of spec ``baseline``, paired over the seeds both finished."""
    labels: dict[str, str] = {}
    late: dict[str, dict[int, float]] = {}
    for result in results:
        labels.setdefault(result.variant.spec, result.variant.label)
        rewards = np.array(result.rewards, dtype=float)
        late.setdefault(result.variant.spec, {})[result.seed] = float(rewards[len(rewards) // 2 :].mean())
    base = late.get(baseline, {})
    contrasts = []
    for spec, by_seed in late.items():
        seeds = sorted(by_seed)
        values = [by_seed[seed] for seed in seeds]
        difference = [by_seed[seed] - base[seed] for seed in seeds if seed in base]
        difference_mean, difference_ci95 = _interval(difference) if difference else (None, None)
        contrasts.append(Contrast(labels[spec], spec, seeds, values, *_interval(values), difference,
                                  difference_mean, difference_ci95))  # fmt: skip
    return contrasts
