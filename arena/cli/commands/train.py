"""``arena train AGENT --vs OPPONENT``: any learning player (tabular Q-L, MPRL, DQN) learns online through
the one trainer (:mod:`tournaments.competitions.training`), with a live progress bar; the run is stored as
it goes in OUT/results.sqlite and the same command resumes a killed run. At the end OUT holds the learner's
checkpoint, the best-evaluated one (with evaluations), the learning curve (CSV and PNG) and their metadata."""

from __future__ import annotations

import sys
from collections.abc import Callable
from contextlib import ExitStack
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from agents import registry
from agents.spec import parse_spec
from arena.cli.commands.common import (
    TIMING_HELP,
    Tally,
    console,
    fail,
    number,
    require_positive,
    resumable,
    user_errors,
)
from arena.core.bounds import BOUNDS
from arena.core.files import write_bytes, write_json, write_text
from arena.core.folders import claim_folder
from arena.worlds.pong.scoreboard import DEFAULT_MAX_STEPS
from tournaments.play.openings import PAPER

if TYPE_CHECKING:
    from tournaments.competitions.training.loop import TrainingRun
    from tournaments.reports.tensorboard import TensorBoardCurve
    from tournaments.results.configs import TrainingConfig
    from tournaments.results.records import CurvePoint
    from tournaments.results.store import ResultStore

STORE, CHECKPOINT, BEST_CHECKPOINT = "results.sqlite", "agent.ckpt", "best.ckpt"
CURVE_CSV, CURVE_PNG, METADATA = "curve.csv", "curve.png", "agent.json"


def train_command(
    agent: Annotated[
        str | None,
        typer.Argument(help="Learning player spec, e.g. mprl(h_y=6), dqn(lr=1e-3); with --resume, OUT's run's."),
    ] = None,
    vs: Annotated[
        str,
        typer.Option(
            "--vs",
            help="Opponent spec; 'cpu' for the Atari; or a pool, one per game in turn, e.g. cpu,tracker,mpc,self "
            "(self: the learner's own snapshot).",
        ),
    ] = "cpu",
    episodes: Annotated[
        int | None,
        typer.Option(
            help=f"Episodes (games to --points) to learn over (default: the player's, e.g. 50); 1-{BOUNDS['episodes']}."
        ),
    ] = None,
    steps: Annotated[
        int | None,
        typer.Option(
            help=f"Env steps to learn over instead of episodes (default for dqn: 500000); 1-{BOUNDS['steps']}."
        ),
    ] = None,
    seed: Annotated[int, typer.Option(help="Seed; the same seed gives the same run.")] = 0,
    points: Annotated[int, typer.Option(help=f"Points that win a game (21 in Atari Pong); 1-{BOUNDS['points']}.")] = 21,
    max_steps: Annotated[
        int, typer.Option(help=f"Step cap that truncates a game; at most {BOUNDS['max_steps']}.")
    ] = DEFAULT_MAX_STEPS,
    eval_every: Annotated[
        int | None, typer.Option(help="Env steps between greedy evaluations; 0: none (default: the player's).")
    ] = None,
    eval_games: Annotated[
        int, typer.Option(help=f"Greedy games per evaluation (per opponent); 1-{BOUNDS['eval_games']}.")
    ] = 3,
    sides: Annotated[
        str, typer.Option(help="right: the learner plays the right paddle; both: right and left in turn.")
    ] = "right",
    sampling: Annotated[
        str,
        typer.Option(
            help="How a pool's opponent is chosen: cycle (in turn) or pfsp (prioritized fictitious self-play: drawn "
            "by how hard each is for the learner, self a population of its last snapshots)."
        ),
    ] = "cycle",
    openings: Annotated[
        str, typer.Option(help="Where games start: none (the paper's protocol), noop[:K] or random[:K].")
    ] = PAPER,
    sticky: Annotated[
        float, typer.Option(parser=number, help="Sticky-action probability (0.25 in Machado et al. 2018).")
    ] = 0.0,
    timing: Annotated[str, typer.Option(help=TIMING_HELP)] = "fair",
    threads: Annotated[int, typer.Option(help="Torch CPU threads for players built on torch (1 is fastest).")] = 1,
    envs: Annotated[
        int, typer.Option(help="Games played at once, the learner acting in all in one call (dqn); 1: one by one.")
    ] = 1,
    env_process: Annotated[
        bool,
        typer.Option(
            "--env-process/--no-env-process",
            help="With --envs above 1: step the envs in a worker process on a second core (a free one: on a busy "
            "machine it is slower) while the learner learns, the games in two halves taking turns; its numbers "
            "differ from one batch's for the same seed, and the config says which it was.",
        ),
    ] = False,
    save_every: Annotated[
        int,
        typer.Option(help="Also write the checkpoint and the curve to OUT every this many episodes; 0: at the end."),
    ] = 0,
    tensorboard: Annotated[
        Path | None, typer.Option(help="Also write the learning curve as TensorBoard event files into this folder.")
    ] = None,
    resume: Annotated[
        bool,
        typer.Option("--resume", help="Go on with the run stored in OUT (its AGENT and options), from its last game."),
    ] = False,
    out: Annotated[
        Path, typer.Option(help="Folder for the run: new, or one this command started (it resumes there).")
    ] = Path("runs/train"),
) -> None:
    """Let AGENT learn online against --vs; write its checkpoint, the learning curve and their metadata to OUT.

    The player's hyper-parameters are its spec's (`arena agents` lists them): e.g. dqn(lr=0.001,eps_steps=50000).
    Rerunning the same command with the same --out resumes a killed run from its last stored game, and so does
    `arena train --resume --out OUT`.

    Examples: arena train mprl --vs cpu --episodes 50 --seed 0 --out runs/mprl-s0
              arena train dqn --vs cpu --steps 300000 --seed 0 --envs 8 --out runs/dqn-8
              arena train dqn --vs cpu,tracker,mpc,mprl,self --sides both --sampling pfsp --steps 1000000 \
                  --eval-every 100000 --eval-games 16 --out runs/dqn-league
              arena train --resume --out runs/dqn-league
    """
    from tournaments.competitions.training.config import training_config
    from tournaments.reports.tensorboard import TensorBoardCurve
    from tournaments.results.store import ResultStore

    budget = {name: value for name, value in (("episodes", episodes), ("steps", steps)) if value is not None}
    require_positive(points=points, max_steps=max_steps, eval_games=eval_games, threads=threads, envs=envs, **budget)
    if save_every < 0:
        fail(f"--save-every must be 0 (at the end) or more, got {save_every}")
    with user_errors():
        if resume:
            config = _stored_config(out, agent)
        else:
            if agent is None:
                fail("give the learning player AGENT, or --resume to go on with the run in --out")
            defaults = registry.entry(parse_spec(agent).name).cls.training_defaults
            if episodes is None and steps is None:
                episodes, steps = defaults.get("episodes"), defaults.get("steps")
            every = defaults.get("eval_every", 0) if eval_every is None else eval_every
            config = training_config(
                agent, vs, episodes, steps, seed, points, max_steps, every, eval_games, envs, sides, openings, sticky,
                env_process, timing, sampling,
            )  # fmt: skip
        _set_torch_threads(threads)
        store_path = _training_folder(out, config)
        tally = Tally("steps" if config.steps is not None else "episodes")
        with resumable(tally, store_path), ResultStore(store_path) as store, ExitStack() as logs:
            board = logs.enter_context(TensorBoardCurve(tensorboard)) if tensorboard is not None else None
            run = _train_with_progress(
                config, store, lambda so_far: _write_outputs(out, so_far, quiet=True), save_every, board, tally
            )
    _write_outputs(out, run)


def _stored_config(out: Path, agent: str | None) -> TrainingConfig:
    """The config of the run ``--resume`` goes on with: the latest in OUT's results file."""
    from tournaments.results.store import ResultStore

    if agent is not None:
        fail("--resume goes on with the run stored in --out: give no AGENT (nor other options)")
    store = out / STORE
    if not store.is_file():
        fail(f"nothing to resume: {out} holds no training run ({STORE} is missing)")
    with ResultStore(store, readonly=True) as existing:
        held = existing.trainings()
    if not held:
        fail(f"nothing to resume: {store} holds no training run")
    return held[-1].config


def _set_torch_threads(threads: int) -> None:
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(threads)


def _training_folder(out: Path, config: TrainingConfig) -> Path:
    """OUT's results file, once OUT is claimed for this run (:func:`arena.core.folders.claim_folder`): a new or
    empty folder, or one that holds this very run."""
    from tournaments.results.store import ResultStore

    store = out / STORE

    def held(folder: Path) -> list[TrainingConfig]:
        if not (folder / STORE).is_file():
            return []
        with ResultStore(folder / STORE, readonly=True) as existing:
            return [run.config for run in existing.trainings()]

    def differences(folder: Path) -> str | None:
        configs = held(folder)
        if not configs:
            return None
        there, here = configs[-1].to_dict(), config.to_dict()
        changed = "; ".join(
            f"{key} {here[key]} here, {there.get(key)} there" for key in here if here[key] != there.get(key)
        )
        return f"{folder} holds another training run ({changed}); choose a new --out directory"

    claim_folder(out, "training run", config.digest(), lambda folder: config in held(folder), differences)
    return store


def _train_with_progress(
    config: TrainingConfig,
    store: ResultStore,
    on_checkpoint: Callable[[TrainingRun], None],
    save_every: int,
    board: TensorBoardCurve | None,
    tally: Tally,
) -> TrainingRun:
    """Train with a progress bar; ``tally`` counts the episodes (or steps) stored, of the run's budget, for
    the line an interrupt prints."""
    from tournaments.competitions.training.loop import train

    by_steps = config.steps is not None
    total = config.steps if by_steps else config.episodes
    assert total is not None
    columns = (
        TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), TimeRemainingColumn()
    )  # fmt: skip
    with Progress(*columns, console=console, transient=not console.is_terminal) as progress:
        task = progress.add_task(escape(f"{config.learner} vs {config.opponent}"), total=total)
        rewards: list[float] = []

        def on_start(curve: list[CurvePoint]) -> None:
            trained = [point for point in curve if point.kind == "train"]
            if trained:
                console.print(f"resuming: {len(trained)} episodes, {trained[-1].step} steps already stored")
            rewards.extend(point.game_reward for point in trained)
            done = (trained[-1].step if by_steps else len(trained)) if trained else 0
            progress.update(task, completed=done)
            tally.started(done, total)

        def on_point(point: CurvePoint) -> None:
            if board is not None:
                board.add(point)
            if point.kind == "eval":
                against = f" vs {point.opponent}" if len(config.pool) > 1 else ""
                spread = point.stats["game_reward_sd"]
                console.print(
                    f"step {point.step}: greedy evaluation{against} {point.game_reward:+.2f} "
                    f"(sd {spread:.2f} over {config.eval_games} games)",
                    highlight=False,
                    markup=False,
                )
                return
            rewards.append(point.game_reward)
            mean = sum(rewards) / len(rewards)
            description = escape(
                f"{config.learner} vs {config.opponent}: last {point.game_reward:+.0f}, mean {mean:+.2f}"
            )
            tally.stored = point.step if by_steps else point.episode
            progress.update(task, completed=tally.stored, description=description)

        return train(
            config, store, on_start=on_start, on_point=on_point, on_checkpoint=on_checkpoint, save_every=save_every
        )


def _write_outputs(out: Path, run: TrainingRun, quiet: bool = False) -> None:
    """The checkpoints, the curve and the metadata, each file written whole (atomically); ``quiet``: a
    periodic save (``--save-every``), reported by nothing but the files."""
    from tournaments.competitions.checkpoints import checkpoint_bytes
    from tournaments.reports.curve_csv import curve_csv
    from tournaments.reports.figures.curves import training_curve_figure

    write_bytes(out / CHECKPOINT, checkpoint_bytes(run.learner))
    if run.best is not None:
        write_bytes(out / BEST_CHECKPOINT, run.best)
    write_text(out / CURVE_CSV, curve_csv(run.curve))
    write_bytes(out / CURVE_PNG, training_curve_figure(run.curve))
    write_json(out / METADATA, _metadata(run))
    if quiet:
        return
    trained = [point for point in run.curve if point.kind == "train"]
    mean = sum(point.game_reward for point in trained) / max(1, len(trained))
    stats = ", ".join(f"{name}={value:.4g}" for name, value in trained[-1].stats.items()) if trained else "none"
    console.print(f"mean game reward {mean:+.2f} over {len(trained)} episodes; stats after the last: {stats}")
    names = (CHECKPOINT, BEST_CHECKPOINT, CURVE_CSV, CURVE_PNG, METADATA)
    files = ", ".join(name for name in names if (out / name).exists())
    learner = run.training.config.learner if run.training is not None else "AGENT"
    console.print(f"wrote {files} in {out} (load with {learner}@{out / CHECKPOINT})", soft_wrap=True)


def _metadata(run: TrainingRun) -> dict[str, Any]:
    """What a checkpoint's JSON says: the command and the run's config (seed, opponents, budget), the
    budget spent, wall time, the evaluations (each opponent's mean game reward) and the arena version."""
    from arena import __version__
    from tournaments.competitions.training.evaluation import best_evaluation

    games = run.training.config.eval_games if run.training is not None else 1
    best = best_evaluation(run.evaluations, games)
    return {
        "command": ["arena", *sys.argv[1:]],
        "arena_version": __version__,
        "training": run.training.config.to_dict() if run.training is not None else None,
        "checkpoint": CHECKPOINT,
        "best_checkpoint": BEST_CHECKPOINT if run.best is not None else None,
        "episodes": run.episodes,
        "steps": run.steps,
        "train_s": round(run.train_s, 1),
        "steps_per_s": round(run.steps / run.train_s, 1) if run.train_s else None,
        "evaluations": [
            {
                "step": point.step,
                "opponent": point.opponent,
                "side": point.side,
                "game_reward": point.game_reward,
                "game_reward_sd": point.stats["game_reward_sd"],
            }
            for point in run.evaluations
        ],
        "best_eval_step": best[0] if best is not None else None,
        "best_eval_lower_bound": best[1] if best is not None else None,
    }
