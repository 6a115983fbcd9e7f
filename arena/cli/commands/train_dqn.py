"""``arena train-dqn``: train a DQN player, with a live progress bar, a learning curve and checkpoints."""

from __future__ import annotations

import csv
import sys
from collections.abc import Callable
from dataclasses import asdict, fields
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from agents.spec import parse_spec
from arena.cli.commands.common import console, fail, require_positive, user_errors
from arena.core.files import write_json

if TYPE_CHECKING:  # torch and TorchRL are imported when the command runs, so the CLI starts fast
    from tournaments.competitions.dqn_training import TrainProgress, TrainResult

MODES = ("features", "pixels")  # agents.dqn.MODES

FINAL_CHECKPOINT, BEST_CHECKPOINT = "dqn_final.pt", "dqn_best.pt"
CURVE_CSV, CURVE_PNG = "learning_curve.csv", "learning_curve.png"


def train_dqn(
    vs: Annotated[str, typer.Option(help="Opponent spec: 'cpu' (the Atari) or any player, e.g. tracker.")] = "cpu",
    steps: Annotated[int, typer.Option(help="Env steps to learn from (the game in progress is finished).")] = 500_000,
    seed: Annotated[int, typer.Option(help="Seed of the network, exploration and games.")] = 0,
    out: Annotated[Path, typer.Option(help="New directory for checkpoints, metadata and the learning curve.")] = Path(
        "runs/dqn"
    ),
    mode: Annotated[str, typer.Option(help="Observation: 'features' (MLP) or 'pixels' (Nature CNN).")] = "features",
    eval_every: Annotated[int, typer.Option(help="Env steps between greedy evaluations.")] = 25_000,
    eval_games: Annotated[int, typer.Option(help="Greedy games per evaluation.")] = 3,
    points: Annotated[int, typer.Option(help="Points that win a game (21 in Atari Pong).")] = 21,
    lr: Annotated[float, typer.Option(help="Adam learning rate.")] = 5e-4,
    batch_size: Annotated[int, typer.Option(help="Minibatch size.")] = 128,
    buffer_size: Annotated[int, typer.Option(help="Replay buffer capacity (transitions).")] = 100_000,
    learning_starts: Annotated[int, typer.Option(help="Env steps before the first update.")] = 5_000,
    train_every: Annotated[int, typer.Option(help="Env steps per minibatch update.")] = 4,
    eps_steps: Annotated[int, typer.Option(help="Env steps over which epsilon anneals from 1 to eps-end.")] = 100_000,
    eps_end: Annotated[float, typer.Option(help="Final exploration rate.")] = 0.02,
    double_dqn: Annotated[bool, typer.Option(help="Double DQN targets.")] = True,
    threads: Annotated[int, typer.Option(help="Torch CPU threads (1 is fastest for the small MLP).")] = 1,
) -> None:
    """Train a TorchRL DQN against an opponent and write the checkpoints and learning curve into OUT.

    Periodic greedy evaluations pick the best weights (dqn_best.pt); dqn_final.pt holds the last ones;
    each has a .json with the command line, steps, seed, evaluation score and version.

    Example: arena train-dqn --vs cpu --steps 300000 --seed 0 --out runs/dqn
    """
    require_positive(steps=steps, eval_every=eval_every, eval_games=eval_games, points=points, threads=threads)
    if mode not in MODES:
        fail(f"--mode must be one of {', '.join(MODES)}, got {mode!r}")
    if out.exists():
        fail(f"{out} already exists; give a new --out directory (results are never overwritten)")
    if not out.parent.is_dir():
        fail(f"cannot create {out}: directory {out.parent} does not exist")
    import torch

    from agents import dqn_training

    torch.set_num_threads(threads)
    agent_params: dict[str, Any] = dict(
        lr=lr,
        batch_size=batch_size,
        buffer_size=buffer_size,
        learning_starts=learning_starts,
        train_every=train_every,
        eps_steps=eps_steps,
        eps_end=eps_end,
        double_dqn=double_dqn,
    )
    metadata: dict[str, Any] = dict(
        mode=mode, opponent=vs, seed=seed, eval_games=eval_games, points_to_win=points, agent=agent_params
    )

    def save_best(result: TrainResult) -> None:
        """After each evaluation: the best weights so far, their metadata and the curve so far."""
        if result.best_eval_step == result.steps and result.best_state is not None:
            _save(result, result.best_state, out / BEST_CHECKPOINT, metadata, result.best_eval_reward)
        write_curve(result, out)

    with user_errors():
        parse_spec(vs)
        out.mkdir()
        result = _train_with_progress(
            steps,
            lambda on_progress: dqn_training.train_dqn(
                steps,
                seed,
                vs,
                mode,
                eval_every,
                eval_games,
                points,
                agent_params,
                on_progress,
                on_evaluation=save_best,
            ),
        )
    _save(result, result.agent.actor.state_dict(), out / FINAL_CHECKPOINT, metadata, result.final_eval_reward)
    write_curve(result, out)
    console.print(
        f"{result.steps} steps, {result.games} games in {result.wall_s:.0f} s ({result.steps_per_s:.0f} steps/s); "
        f"best greedy evaluation {result.best_eval_reward:+.2f} at step {result.best_eval_step}; written to {out}"
    )


def _save(
    result: TrainResult, weights: dict[str, Any], path: Path, metadata: dict[str, Any], eval_reward: float | None
) -> None:
    """A checkpoint of ``weights`` and its metadata JSON next to it (same name, .json)."""
    from agents.dqn import save_checkpoint

    save_checkpoint(path, result.agent.config, weights, result.steps)
    write_json(
        path.with_suffix(".json"),
        {
            **metadata,
            "checkpoint": path.name,
            "steps": result.steps,
            "games": result.games,
            "wall_s": round(result.wall_s, 1),
            "steps_per_s": round(result.steps_per_s, 1),
            "eval_reward": eval_reward,
            "best_eval_step": result.best_eval_step,
        },
    )


def _train_with_progress(steps: int, train: Callable[[Callable[[TrainProgress], None]], TrainResult]) -> TrainResult:
    """Run ``train(on_progress)`` under a Rich bar of ``steps``; without a terminal (a log file), one line
    every 10,000 steps instead."""
    columns = (
        TextColumn("training"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[status]}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=console, transient=not sys.stdout.isatty()) as progress:
        task = progress.add_task("train", total=steps, status="")

        def on_progress(update: TrainProgress) -> None:
            evaluation = "-" if update.eval_reward is None else f"{update.eval_reward:+.2f}"
            status = (
                f"{update.steps_per_s:.0f} steps/s  loss {update.loss:.4f}  eps {update.epsilon:.3f}  "
                f"eval {evaluation}  games {update.games}"
            )
            progress.update(task, completed=min(update.steps, steps), status=status)
            if not sys.stdout.isatty() and update.steps % 10_000 == 0:
                console.print(f"step {update.steps}: {status}")

        return train(on_progress)


def write_curve(result: TrainResult, out: Path) -> None:
    """The learning curve as CSV (one row per training game and per evaluation) and as a PNG plot."""
    with (out / CURVE_CSV).open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=[f.name for f in fields(result.curve[0])])
        writer.writeheader()
        writer.writerows(asdict(point) for point in result.curve)
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib import pyplot as plt

    figure, axes = plt.subplots(figsize=(8, 4.5))
    for kind, style, label in (("train", ".", "training game (epsilon-greedy)"), ("eval", "o-", "greedy evaluation")):
        points = [p for p in result.curve if p.kind == kind]
        axes.plot([p.step for p in points], [p.game_reward for p in points], style, label=label, alpha=0.7)
    axes.set(xlabel="env steps", ylabel="game reward (own - opponent points)", title="DQN learning curve")
    axes.axhline(0, color="grey", linewidth=0.5)
    axes.legend()
    figure.tight_layout()
    figure.savefig(out / CURVE_PNG, dpi=100)
    plt.close(figure)
