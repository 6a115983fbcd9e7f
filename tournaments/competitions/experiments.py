"""The paper's Pong experiments, each agent variant learning against an opponent (the paper's: the Atari
CPU) over several seeds:

* **fig3** (Figure 3): pure MPC and pure Q-L (left panel) and MPRL with r̄ = 0.1, r̲ = 0, H_y = 5
  (right panel);
* **fig4** (Figure 4): MPRL with H_y ∈ {4, 5, 6}; r̄ ∈ {0.1, 0.3, 0.5, 0.7, 0.9} (r̲ = 0); and
  r̲ ∈ {−0.1, −0.3, −0.5, −0.7, −0.9} (r̄ = 0.1); H_y = 5 wherever it is not the swept parameter;
* **ablation** (beyond the paper): what each part of MPRL contributes (:func:`_ablation`), each variant
  compared with the paper's ``mprl`` seed by seed
  (:func:`~tournaments.results.experiments.paired_contrasts`);
* **plus** (beyond the paper): ``mprl-plus`` against itself with learning off and with the paper's
  crediting, and the paper's ``mprl`` (:func:`_plus`), compared with ``mprl-plus`` seed by seed.

Runs are independent (agent variant × seed): each is a :class:`TrainingJob` for an executor
(:mod:`tournaments.competitions.executors`: a local process pool or a Ray cluster, as tournaments). Seed
``s`` of every variant plays the same game seeds (``derive_seed(s, episode)``), so variants are compared
on the same games, and a run's rows depend only on (spec, seed), not on where it ran.

With a results store (:class:`~tournaments.results.store.ResultStore`) every run's learning curve is
stored by the driver as the run finishes, under the run's :class:`~tournaments.results.configs.TrainingConfig`
(as ``arena train`` stores its runs), so a killed experiment rerun with the same store plays only the runs
it had not finished: a stored run is read back, and gives the same rows as the run (runs are deterministic
in their config). Runs are stored whole, not game by game, so that a worker need not reach the file (a Ray
worker on another machine cannot): a run killed midway is played again from its first game.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from tournaments.competitions.checkpoints import in_results_file
from tournaments.competitions.executors import Executor
from tournaments.competitions.training.loop import train
from tournaments.results.configs import ExperimentConfig, TrainingConfig
from tournaments.results.experiments import RunResult, Variant, episode_rows
from tournaments.results.records import CurvePoint
from tournaments.results.store import ResultStore, StoredTraining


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


BASELINES: dict[str, str] = {"ablation": "mprl", "plus": "mprl-plus"}  # what variants are compared with


def _ablation() -> list[Variant]:
    """MPRL with one part taken out or changed at a time, and the controllers it is made of. The paper's
    ``mprl`` is drawn in both panels (one run per seed).

    * α = 0: Q-L never learns (eq. 2 writes nothing), so MPRL is the fixed controller "MPC on the
      handover, else stay" with ε = 0.01 random Q-L moves; with ε = 0 too ("fixed: MPC or stay") it is
      that controller exactly: MPC when the ball comes and its intercept is more than H_y from the
      paddle, else "stay" (the ties of an all-zero table);
    * ε = 0: the paper's greedy Q-L; r̄ = r̲ = 0: no reward shaping by MPC (Algorithm 1, lines 11-16);
    * random ties: Q-L's ties broken at random instead of going to "stay" (:mod:`agents.qlearning.player`);
    * the authors' crediting of points (:mod:`agents.mprl.crediting`), learning and with α = 0 (which
      must play the games of α = 0: nothing learns, whatever the crediting);
    * ``mpc``: pure MPC, the paper's baseline."""
    parts, others = "MPRL's parts", "crediting and fixed controllers"
    return [
        Variant(parts, "MPRL", BASELINES["ablation"]),
        Variant(parts, "α=0 (no learning)", "mprl(alpha=0)"),
        Variant(parts, "ε=0 (greedy)", "mprl(epsilon=0)"),
        Variant(parts, "r̄=r̲=0 (no shaping)", "mprl(r_agree=0,r_disagree=0)"),
        Variant(parts, "random ties", "mprl(ties=random)"),
        Variant(others, "MPRL", BASELINES["ablation"]),
        Variant(others, "authors' crediting", "mprl(crediting=authors)"),
        Variant(others, "authors' crediting, α=0", "mprl(alpha=0,crediting=authors)"),
        Variant(others, "fixed: MPC or stay", "mprl(alpha=0,epsilon=0)"),
        Variant(others, "MPC", "mpc"),
    ]


def _plus() -> list[Variant]:
    """``mprl-plus`` (beyond the paper, :mod:`agents.mprl.plus`) with its learning or its crediting taken out,
    and the paper's ``mprl``:

    * α = 0: the fixed controller it amounts to, "MPC outside the hit zone, stay inside" (with ε = 0.01
      random moves where Q-L decides): the control of the claim that it learns;
    * the paper's crediting, eq. 2 on the scoring step, on the same hit-zone task: whether the crediting
      of hits is what lets it learn."""
    panel = "mprl-plus"
    return [
        Variant(panel, "MPRL-plus", BASELINES["plus"]),
        Variant(panel, "α=0 (no learning)", "mprl-plus(alpha=0)"),
        Variant(panel, "paper's crediting", "mprl-plus(crediting=paper)"),
        Variant(panel, "MPRL (paper)", "mprl"),
    ]


EXPERIMENTS: dict[str, Callable[[], list[Variant]]] = {
    "fig3": _fig3, "fig4": _fig4, "ablation": _ablation, "plus": _plus,
}  # fmt: skip


@dataclass(frozen=True)
class TrainingOutcome:
    """A learning run as it finished: its learning curve, or the error that stopped it."""

    spec: str
    seed: int
    curve: list[CurvePoint]
    wall_s: float
    error: str | None = None
    infrastructure: bool = False  # its worker died under it (executors)

    @property
    def rows(self) -> list[dict[str, object]]:
        """The run's CSV rows (without panel and label)."""
        return episode_rows(self.spec, self.seed, self.curve)


@dataclass(frozen=True)
class TrainingJob:
    """One learning run from scratch, the training run ``config``: a job of the executors
    (:class:`tournaments.competitions.executors.Job`)."""

    config: TrainingConfig

    @property
    def spec(self) -> str:
        return self.config.learner

    @property
    def seed(self) -> int:
        return self.config.seed

    @property
    def name(self) -> str:
        return f"run {self.spec} seed {self.seed}"

    @property
    def limit_s(self) -> float | None:
        return None

    def run(self) -> TrainingOutcome:
        """Learn from scratch: the run's curve, one point per episode."""
        curve = train(self.config).curve  # a player that does not learn (pure MPC) just plays
        return TrainingOutcome(self.spec, self.seed, curve, sum(e.wall_s for e in curve))

    def failed(self, error: str, wall_s: float, infrastructure: bool = False) -> TrainingOutcome:
        """A run that did not finish: no curve, the traceback (or its worker's end) as its error."""
        return TrainingOutcome(self.spec, self.seed, [], wall_s, error, infrastructure)


@dataclass
class ExperimentResult:
    """The finished runs of an experiment, one per variant and seed in the order of the figure, the runs
    that failed (a failed run's variants have no curve for that seed), and how many runs were read back
    from the store instead of played."""

    runs: list[RunResult] = field(default_factory=list)
    failed: list[TrainingOutcome] = field(default_factory=list)
    stored: int = 0


def _variants(config: ExperimentConfig, only: tuple[str, ...]) -> list[Variant]:
    """The variants of ``config``'s experiment, or those whose spec is in ``only``."""
    return [v for v in EXPERIMENTS[config.experiment]() if not only or v.spec in only]


def experiment_jobs(config: ExperimentConfig, seeds: int, only: tuple[str, ...] = ()) -> list[TrainingJob]:
    """The runs of ``config`` (of its variants whose spec is in ``only``) for seeds 0..seeds−1: one per spec
    and seed (variants with the same spec, a figure's shared default point, share one run per seed: runs
    are deterministic in (spec, seed))."""
    specs = dict.fromkeys(variant.spec for variant in _variants(config, only))
    return [TrainingJob(config.training(spec, seed)) for spec in specs for seed in range(seeds)]


@dataclass(frozen=True)
class RunCallbacks:
    """What a caller of :func:`run_experiment` is told: how many runs were read back from the store, each
    run played (not those read back), and each run that failed."""

    on_read_back: Callable[[int], None] | None = None
    on_run: Callable[[RunResult], None] | None = None
    on_failure: Callable[[TrainingOutcome], None] | None = None


NO_CALLBACKS = RunCallbacks()


def _read_back(
    store: ResultStore, jobs: list[TrainingJob], episodes: int, finished: Callable[[TrainingOutcome], object]
) -> dict[TrainingJob, tuple[StoredTraining, int]]:
    """Pass every run the store holds whole (``episodes`` games) to ``finished``; the others, each with the
    store's run and how many of its points are stored, to play."""
    trainings: dict[TrainingJob, tuple[StoredTraining, int]] = {}
    for job in jobs:
        training = store.start(in_results_file(job.config, store.path))
        curve = store.curve(training)
        if sum(point.kind == "train" for point in curve) >= episodes:
            finished(TrainingOutcome(job.spec, job.seed, curve, sum(point.wall_s for point in curve)))
        else:
            trainings[job] = training, len(curve)
    return trainings


def run_experiment(
    config: ExperimentConfig,
    seeds: int,
    executor: Executor,
    only: tuple[str, ...] = (),
    store: ResultStore | None = None,
    callbacks: RunCallbacks = NO_CALLBACKS,
) -> ExperimentResult:
    """Every variant of ``config`` (or those whose spec is in ``only``) for seeds 0..seeds−1, on
    ``executor``; with a ``store``, the runs it holds are read back and every run that finishes is stored
    (see the module docstring). A run that raises is reported to ``callbacks.on_failure`` and in the
    result's ``failed`` (and is not stored: a rerun plays it again); the others go on."""
    variants = _variants(config, only)
    result = ExperimentResult()

    def finished(run: TrainingOutcome) -> list[RunResult]:
        runs = [
            RunResult(variant, run.seed, [{"panel": variant.panel, "label": variant.label} | row for row in run.rows])
            for variant in variants
            if variant.spec == run.spec
        ]
        result.runs.extend(runs)
        return runs

    jobs = experiment_jobs(config, seeds, only)
    trainings = _read_back(store, jobs, config.episodes, finished) if store is not None else {}
    playing = [job for job in jobs if store is None or job in trainings]
    result.stored = len(jobs) - len(playing)
    if callbacks.on_read_back is not None:
        callbacks.on_read_back(result.stored)
    for run in executor.run(playing):
        if run.error is not None:
            result.failed.append(run)
            if callbacks.on_failure is not None:
                callbacks.on_failure(run)
            continue
        if store is not None:  # a run the store held in part continues it (runs are deterministic)
            training, stored = trainings[TrainingJob(config.training(run.spec, run.seed))]
            store.record_points(training, stored, run.curve[stored:], {})
        for played in finished(run):
            if callbacks.on_run is not None:
                callbacks.on_run(played)
    result.runs.sort(key=lambda r: (variants.index(r.variant), r.seed))
    result.failed.sort(key=lambda r: (r.spec, r.seed))
    return result
