"""The paper's Pong experiments, each agent variant learning against the Atari CPU over several seeds:

* **fig3** (Figure 3): pure MPC and pure Q-L (left panel) and MPRL with r̄ = 0.1, r̲ = 0, H_y = 5
  (right panel);
* **fig4** (Figure 4): MPRL with H_y ∈ {4, 5, 6}; r̄ ∈ {0.1, 0.3, 0.5, 0.7, 0.9} (r̲ = 0); and
  r̲ ∈ {−0.1, −0.3, −0.5, −0.7, −0.9} (r̄ = 0.1); H_y = 5 wherever it is not the swept parameter.

Runs are independent (agent variant × seed): each is a :class:`TrainingJob` for an executor
(:mod:`tournaments.competitions.executors`: a local process pool or a Ray cluster, as tournaments). Seed
``s`` of every variant plays the same game seeds (``derive_seed(s, episode)``), so variants are compared
on the same games, and a run's rows depend only on (spec, seed), not on where it ran.
"""

from __future__ import annotations

import csv
import io
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from arena.core.files import write_text
from tournaments.competitions.executors import Executor
from tournaments.competitions.training import train
from tournaments.results.configs import TrainingConfig

OPPONENT = "cpu"
ROW_FIELDS = (
    "panel",
    "label",
    "spec",
    "seed",
    "episode",
    "game_reward",
    "steps",
    "truncated",
    "wall_s",
    "mpc_share",
    "ql_in_shaped_share",
    "q_states",
    "q_table_mb",
)


@dataclass(frozen=True)
class Variant:
    """One curve of a figure: which panel, its legend label and the agent spec."""

    panel: str
    label: str
    spec: str


def _fig3() -> list[Variant]:
    alone = "MPC and Q-L alone"
    return [Variant(alone, "MPC", "mpc"), Variant(alone, "Q-L", "ql"), Variant("MPRL", "MPRL", "mprl")]


def _fig4() -> list[Variant]:
    def mprl(h_y: int = 5, r_agree: float = 0.1, r_disagree: float = 0.0) -> str:
        # every parameter spelt out, so the shared default point (H_y=5, r̄=0.1, r̲=0) is one run
        return f"mprl(h_y={h_y},r_agree={r_agree},r_disagree={r_disagree})"

    variants = [Variant("H_y (r̄=0.1, r̲=0)", f"H_y={h}", mprl(h_y=h)) for h in (4, 5, 6)]
    variants += [Variant("r̄ (H_y=5, r̲=0)", f"r̄={r}", mprl(r_agree=r)) for r in (0.1, 0.3, 0.5, 0.7, 0.9)]
    variants += [Variant("r̲ (H_y=5, r̄=0.1)", f"r̲={r}", mprl(r_disagree=r)) for r in (-0.1, -0.3, -0.5, -0.7, -0.9)]
    return variants


EXPERIMENTS: dict[str, Callable[[], list[Variant]]] = {"fig3": _fig3, "fig4": _fig4}


@dataclass(frozen=True)
class RunResult:
    variant: Variant
    seed: int
    rows: list[dict[str, object]]

    @property
    def rewards(self) -> list[int]:
        return [int(row["game_reward"]) for row in self.rows]


@dataclass(frozen=True)
class TrainingOutcome:
    """A learning run as it finished: its CSV rows (without panel and label), or the error that stopped it."""

    spec: str
    seed: int
    rows: list[dict[str, object]]
    wall_s: float
    error: str | None = None


@dataclass(frozen=True)
class TrainingJob:
    """One learning run, ``episodes`` games of ``spec`` against the CPU from seed ``seed``: a job of the
    executors (:class:`tournaments.competitions.executors.Job`)."""

    spec: str
    seed: int
    episodes: int
    points_to_win: int
    max_steps: int

    def run(self) -> TrainingOutcome:
        """Learn from scratch and return one row per episode."""
        config = TrainingConfig(
            learner=self.spec, opponent=OPPONENT, episodes=self.episodes, steps=None, seed=self.seed,
            points_to_win=self.points_to_win, max_steps=self.max_steps, eval_every=0, eval_games=0,
        )  # fmt: skip
        curve = train(config).curve  # a player that does not learn (pure MPC) just plays
        rows: list[dict[str, object]] = [
            {
                "spec": self.spec,
                "seed": self.seed,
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
        ]
        return TrainingOutcome(self.spec, self.seed, rows, sum(e.wall_s for e in curve))

    def failed(self, error: str, wall_s: float) -> TrainingOutcome:
        """A run that raised: no rows, the traceback as its error."""
        return TrainingOutcome(self.spec, self.seed, [], wall_s, error)


@dataclass
class ExperimentResult:
    """The finished runs of an experiment, one per variant and seed in the order of the figure, and the
    runs that failed (a failed run's variants have no curve for that seed)."""

    runs: list[RunResult] = field(default_factory=list)
    failed: list[TrainingOutcome] = field(default_factory=list)


def run_experiment(
    name: str,
    seeds: int,
    episodes: int,
    points_to_win: int,
    max_steps: int,
    executor: Executor,
    on_run: Callable[[RunResult], None] | None = None,
    on_failure: Callable[[TrainingOutcome], None] | None = None,
    only: tuple[str, ...] = (),
) -> ExperimentResult:
    """Every variant of experiment ``name`` (or those whose spec is in ``only``) for seeds 0..seeds−1,
    on ``executor``. Variants with the same spec (a figure's shared default point) share one run per
    seed: runs are deterministic in (spec, seed). A run that raises is reported to ``on_failure`` and
    in the result's ``failed``; the others go on."""
    variants = [v for v in EXPERIMENTS[name]() if not only or v.spec in only]
    jobs = [
        TrainingJob(spec, seed, episodes, points_to_win, max_steps)
        for spec in dict.fromkeys(v.spec for v in variants)
        for seed in range(seeds)
    ]
    result = ExperimentResult()
    for run in executor.run(jobs):
        if run.error is not None:
            result.failed.append(run)
            if on_failure is not None:
                on_failure(run)
            continue
        for variant in (v for v in variants if v.spec == run.spec):
            rows = [{"panel": variant.panel, "label": variant.label} | row for row in run.rows]
            finished = RunResult(variant, run.seed, rows)
            result.runs.append(finished)
            if on_run is not None:
                on_run(finished)
    result.runs.sort(key=lambda r: (variants.index(r.variant), r.seed))
    result.failed.sort(key=lambda r: (r.spec, r.seed))
    return result


def write_results(results: list[RunResult], csv_path: Path) -> None:
    """All episodes as CSV rows, written atomically."""
    buffer = io.StringIO(newline="")
    writer = csv.DictWriter(buffer, fieldnames=ROW_FIELDS)
    writer.writeheader()
    for result in results:
        writer.writerows(result.rows)
    write_text(csv_path, buffer.getvalue())


def curve_panels(results: list[RunResult]) -> dict[str, dict[str, list[list[int]]]]:
    """The runs' game rewards per panel and label, one list per seed: what
    :func:`tournaments.reports.figures.curves.learning_curves_figure` draws."""
    panels: dict[str, dict[str, list[list[int]]]] = {}
    for result in results:
        panels.setdefault(result.variant.panel, {}).setdefault(result.variant.label, []).append(result.rewards)
    return panels


def load_results(csv_path: Path) -> list[RunResult]:
    """The runs of a CSV written by :func:`write_results`."""
    runs: dict[tuple[str, str, str, int], list[dict[str, object]]] = {}
    with open(csv_path, newline="") as file:
        for row in csv.DictReader(file):
            runs.setdefault((row["panel"], row["label"], row["spec"], int(row["seed"])), []).append(row)
    return [RunResult(Variant(panel, label, spec), seed, rows) for (panel, label, spec, seed), rows in runs.items()]


@dataclass(frozen=True)
class Summary:
    """The issue's targets for one variant over its seeds."""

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
    """The mean of a per-episode share over a run; nan where the CSV predates the field."""
    return float(np.mean([float(row.get(field, "nan")) for row in run.rows]))


def summarise(results: list[RunResult]) -> list[Summary]:
    by_label: dict[str, list[RunResult]] = {}
    for result in results:
        by_label.setdefault(result.variant.label, []).append(result)
    summaries = []
    for label, runs in by_label.items():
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
