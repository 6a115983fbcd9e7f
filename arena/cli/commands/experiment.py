"""``arena experiment fig3|fig4|ablation|plus``: the paper's Pong learning experiments, and the ablations of
MPRL and of ``mprl-plus``, against the Atari CPU or any ``--vs`` opponent
(:mod:`tournaments.competitions.experiments`), as a CSV of every episode, a PNG with mean and 95 % band,
and a table. The ablations also write each variant's paired difference to ``mprl`` (``mprl-plus``) with
its 95 % interval over seeds, as a CSV and a JSON summary. The runs go
to the same executors as tournaments (``--backend local|ray``)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.table import Table

from agents import registry
from agents.spec import split_specs
from arena.cli.commands.common import (
    DEFAULT_WORKERS,
    FAILED_EXIT_CODE,
    AddressOption,
    BackendOption,
    Tally,
    WorkersOption,
    console,
    error_console,
    fail,
    require_positive,
    resumable,
    rule_options,
    user_errors,
)
from arena.core.files import parse_json, write_bytes, write_json
from arena.core.folders import claim_folder

if TYPE_CHECKING:
    from tournaments.competitions.executors import Executor
    from tournaments.competitions.experiments import ExperimentResult, TrainingOutcome
    from tournaments.play.rules import GameRules
    from tournaments.results.configs import ExperimentConfig
    from tournaments.results.experiments import Contrast, RunResult

STORE, CONFIG = "experiment.sqlite", "experiment.json"  # in --out: the runs, and the experiment they are runs of


@rule_options()
def experiment(
    name: Annotated[
        str, typer.Argument(help="Which experiment: fig3 (MPC, Q-L, MPRL), fig4 (MPRL sweeps), ablation, plus.")
    ],
    episodes: Annotated[int, typer.Option(help="Episodes (games) per run; 1-1000000.")] = 50,
    seeds: Annotated[int, typer.Option(help="Seeds (runs) per agent variant; 1-10000.")] = 3,
    workers: WorkersOption = DEFAULT_WORKERS,
    backend: BackendOption = "local",
    address: AddressOption = None,
    out: Annotated[
        Path, typer.Option(help="Directory for NAME.csv, NAME.png...: created, or resumed if it holds this experiment.")
    ] = Path("runs/exp"),
    only: Annotated[str, typer.Option(help="Comma-separated specs: run only these variants (e.g. mprl).")] = "",
    vs: Annotated[str, typer.Option(help="The opponent every variant learns against: cpu or a spec.")] = "cpu",
    *,
    rules: GameRules,
) -> None:
    """Reproduce the paper's Figure 3 or 4, or run the ablation of MPRL: every variant learns against --vs
    (the paper's Atari CPU by default) for --episodes over --seeds, seed s of every variant playing the
    same games. An opponent that learns learns too, as in `arena train`. Games start from the power-on
    position without sticky actions (the paper's protocol, PongDeterministic) unless --openings/--sticky say
    otherwise, as in `arena train`.

    The ablation compares each variant with `mprl` (plus: with `mprl-plus`) seed by seed: the mean game
    reward over the second half of each run (episodes 26-50 of 50) and its difference to the baseline's,
    each with a 95 % Student-t interval over the seeds (NAME-contrasts.csv and NAME.json).

    Every run is stored in OUT/experiment.sqlite as it finishes: rerunning the same command (any --seeds,
    --only, --workers) plays only the runs not stored yet, and writes the files from all of them. A run
    killed midway is played again from its start.

    A run that fails is reported with its traceback; the runs that finished are still written, and the
    command exits with 1.

    Example (quick): arena experiment fig3 --episodes 5 --seeds 2 --out runs/fig3-quick
    """
    from tournaments.competitions.checkpoints import in_results_file
    from tournaments.competitions.executors import make_executor

    require_positive(episodes=episodes, seeds=seeds, workers=workers)
    config = _experiment_config(name, episodes, vs, rules)
    selected = _selected_variants(name, only)
    with user_errors():
        executor = make_executor(backend, workers, address)
        kept = in_results_file(config, out / STORE)
    resumed = _claim_out(out, kept)
    where = f"{workers} processes" if backend == "local" else f"Ray at {address or 'a local cluster'}"
    result = _run(config, seeds, selected, executor, out, where, resumed)
    if result.runs:
        _write_results(config, seeds, result.runs, out)
    _report_failures(result.failed)


def _experiment_config(name: str, episodes: int, vs: str, rules: GameRules) -> ExperimentConfig:
    """The experiment the options describe, its games by ``rules`` (against the Atari CPU, with the default
    timing: a game with one player has none to follow, and ``--timing`` makes it no other experiment); an
    unknown experiment or opponent is refused."""
    from dataclasses import replace

    from agents.entrants import is_cpu, resolve
    from tournaments.competitions.experiments import EXPERIMENTS
    from tournaments.play.rules import FAIR
    from tournaments.results.configs import ExperimentConfig

    if name not in EXPERIMENTS:
        fail(f"unknown experiment {name!r}; choose one of {', '.join(EXPERIMENTS)}")
    with user_errors():
        if not split_specs(vs):
            fail("--vs: give an opponent, cpu or a spec")
        for opponent in split_specs(vs):
            resolve(opponent)
        return ExperimentConfig(
            experiment=name, episodes=episodes, rules=replace(rules, timing=FAIR) if is_cpu(vs) else rules, opponent=vs
        )


def _selected_variants(name: str, only: str) -> tuple[str, ...]:
    """The specs of experiment ``name``'s variants that ``--only`` names, in any spelling of their specs
    (mprl(h_y=6.0) is mprl(h_y=6)); none for all of them."""
    from tournaments.competitions.experiments import EXPERIMENTS

    specs = [variant.spec for variant in EXPERIMENTS[name]()]
    with user_errors():
        variants = {spec: registry.canonical(spec) for spec in specs}
        wanted = {given: registry.canonical(given) for given in split_specs(only)}
    unknown = [given for given, spelt in wanted.items() if spelt not in variants.values()]
    if unknown:
        fail(f"--only {', '.join(unknown)}: not a variant of {name} ({', '.join(specs)})")
    return tuple(dict.fromkeys(spec for spec, spelt in variants.items() if spelt in wanted.values()))


def _stored_config(folder: Path) -> ExperimentConfig | None:
    """The experiment a folder holds, None if it holds none (or a file that is no experiment's config)."""
    from tournaments.results.configs import ExperimentConfig

    try:
        return ExperimentConfig.from_dict(parse_json((folder / CONFIG).read_text(encoding="utf-8"))["config"])
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError):  # a ConfigError is a ValueError
        return None


def _claim_out(out: Path, config: ExperimentConfig) -> bool:
    """Claim ``out`` (:func:`arena.core.folders.claim_folder`) for the experiment ``config``, to start it or
    resume it; whether it is resumed. A folder that holds anything else is refused, the experiment but for
    its opponent's checkpoint content too."""
    from tournaments.competitions.checkpoints import changed_checkpoints

    def explain(folder: Path) -> str | None:
        stored = _stored_config(folder)
        if stored is None:
            return None
        changed = changed_checkpoints(stored, config)
        if changed is not None:
            return (f"the checkpoint of {changed} changed since the experiment in {folder} was played: this is "
                    "another experiment; choose a new --out")  # fmt: skip
        given = ", ".join(f"{key}={value}" for key, value in stored.canonical().items())
        return f"{folder} holds another experiment ({given}); rerun its own command to resume it, or choose a new --out"

    with user_errors():
        resumed = claim_folder(out, "experiment", config.digest(), explain=explain)
        if not (out / CONFIG).is_file():
            write_json(out / CONFIG, {"config": config.to_dict()})
    return resumed


def _run(
    config: ExperimentConfig,
    seeds: int,
    selected: tuple[str, ...],
    executor: Executor,
    out: Path,
    where: str,
    resumed: bool,
) -> ExperimentResult:
    """Play the runs of ``config`` that ``out``'s store does not hold yet, a line for each as it ends."""
    from tournaments.competitions.experiments import RunCallbacks, experiment_jobs, run_experiment
    from tournaments.results.store import ResultStore

    runs = len(experiment_jobs(config, seeds, selected))  # variants with the same spec share a run
    what = f"{runs} runs of {config.episodes} episodes against {config.opponent}"
    console.print(f"{config.experiment}: {what} on {where}", markup=False)
    tally, played = Tally("runs", total=runs), set()

    def on_run(result: RunResult) -> None:
        if (result.variant.spec, result.seed) not in played:  # a run drawn as two variants is stored once
            played.add((result.variant.spec, result.seed))
            tally.one_more()
        mean = sum(result.rewards) / len(result.rewards)
        console.print(f"  done {result.variant.spec} seed {result.seed}: mean game reward {mean:+.2f}")

    def on_failure(run: TrainingOutcome) -> None:
        console.print(f"  [red]failed[/] {run.spec} seed {run.seed} after {run.wall_s:.1f} s", highlight=False)

    callbacks = RunCallbacks(lambda stored: tally.started(stored, runs), on_run, on_failure)
    with user_errors(), ResultStore(out / STORE) as store, resumable(tally, out / STORE):
        result = run_experiment(config, seeds, executor, selected, store, callbacks)
    if resumed or result.stored:
        console.print(f"{result.stored} of {runs} runs were read back from {out / STORE}", markup=False)
    return result


def _write_results(config: ExperimentConfig, seeds: int, runs: list[RunResult], out: Path) -> None:
    """NAME.csv and NAME.png of the runs and their summary table; for an ablation, the contrasts too."""
    from agents.entrants import is_cpu
    from tournaments.competitions.experiments import BASELINES
    from tournaments.reports.experiments import write_results
    from tournaments.reports.figures.curves import learning_curves_figure
    from tournaments.results.experiments import curve_panels

    name = config.experiment
    csv_path, png_path = out / f"{name}.csv", out / f"{name}.png"
    title = f"{name}: game reward vs episode against {'the Atari CPU' if is_cpu(config.opponent) else config.opponent}"
    with user_errors():
        write_results(runs, csv_path)
        write_bytes(png_path, learning_curves_figure(curve_panels(runs), title))
    console.print(summary_table(runs, config.episodes))
    written = [csv_path, png_path]
    if name in BASELINES:
        written += _write_contrasts(config, seeds, runs, BASELINES[name], out)
    console.print(f"wrote {', '.join(map(str, written))}", markup=False, soft_wrap=True)


def _write_contrasts(
    config: ExperimentConfig, seeds: int, runs: list[RunResult], baseline: str, out: Path
) -> list[Path]:
    """NAME-contrasts.csv and NAME.json, each variant paired with ``baseline``, and their table."""
    from tournaments.reports.experiments import contrasts_summary, write_contrasts
    from tournaments.results.experiments import paired_contrasts

    contrasts = paired_contrasts(runs, baseline)
    contrasts_path, json_path = out / f"{config.experiment}-contrasts.csv", out / f"{config.experiment}.json"
    summary = config.to_dict() | {"seeds": list(range(seeds))} | contrasts_summary(contrasts, baseline, config.episodes)
    with user_errors():
        write_contrasts(contrasts, contrasts_path)
        write_json(json_path, summary)
    console.print(contrast_table(contrasts, baseline, config.episodes))
    return [contrasts_path, json_path]


def _report_failures(failed: list[TrainingOutcome]) -> None:
    """Each failed run's traceback, and exit code 1 if any failed."""
    if failed:
        for run in failed:
            error_console.print(f"{run.spec} seed {run.seed} failed:\n{run.error}", markup=False, highlight=False)
        console.print(f"[red]{len(failed)} run(s) failed[/]; tracebacks above", highlight=False)
        raise typer.Exit(FAILED_EXIT_CODE)


def summary_table(results: list[RunResult], episodes: int) -> Table:
    """Per variant, one value per seed: the issue's targets (second-half mean, mean from episode 11, games
    lost after episode 5), games cut by the step cap, run minutes, the final Q-table memory, MPRL's
    share of MPC-controlled steps and the share of Q-L's decisions in states r̄/r̲ had reached."""
    from tournaments.results.experiments import summarise

    half = episodes // 2
    table = Table(title="one value per seed")
    columns = ("variant", "mean (all)", f"mean ep {half + 1}-{episodes}", "mean ep 11+", "lost after ep 5")
    for column in (*columns, "capped games", "run min", "Q-table MB", "MPC share", "Q-L in shaped"):
        table.add_column(column, justify="right")
    for s in summarise(results):
        table.add_row(
            s.label,
            f"{s.mean_all:+.2f}",
            " ".join(f"{value:+.1f}" for value in s.late_mean),
            " ".join(f"{value:+.1f}" for value in s.from_11_mean),
            " ".join(map(str, s.losses_after_5)),
            " ".join(map(str, s.truncated)),
            " ".join(f"{value:.1f}" for value in s.minutes),
            " ".join(f"{value:.2f}" for value in s.q_table_mb),
            " ".join(f"{value:.3f}" for value in s.mpc_share),
            " ".join(f"{value:.3f}" for value in s.ql_in_shaped),
        )
    return table


def _interval(interval: tuple[float, float] | None) -> str:
    return "—" if interval is None else f"[{interval[0]:+.2f}, {interval[1]:+.2f}]"


def contrast_table(contrasts: list[Contrast], baseline: str, episodes: int) -> Table:
    """Per variant: the mean game reward over the second half of each run, per seed and over seeds with
    its 95 % interval, and the paired difference to ``baseline`` with its interval."""
    window = f"ep {episodes // 2 + 1}-{episodes}"
    table = Table(title=f"paired with {baseline} on the same seeds (95 % Student-t intervals over seeds)")
    for column in ("variant", "spec", f"mean {window} per seed", "mean", "95 % CI", f"− {baseline}", "95 % CI"):
        table.add_column(column, justify="right")
    for c in contrasts:
        difference = "—" if c.difference_mean is None else f"{c.difference_mean:+.2f}"
        table.add_row(
            c.label, c.spec, " ".join(f"{value:+.1f}" for value in c.late_mean), f"{c.mean:+.2f}",
            _interval(c.ci95), difference, _interval(c.difference_ci95),
        )  # fmt: skip
    return table
