"""What ``arena train`` shows and writes: its progress as the points come (:class:`ShownProgress`), and
OUT's files (:func:`write_outputs`): the learner's checkpoint, the best-evaluated one, the learning curve
(CSV and PNG) and their metadata."""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rich.markup import escape
from rich.progress import Progress

from agents.spec import parse_spec
from arena.cli.commands.common import Tally, console
from arena.core.files import write_bytes, write_json, write_text

if TYPE_CHECKING:
    from tournaments.competitions.training.loop import TrainingRun
    from tournaments.reports.tensorboard import TensorBoardCurve
    from tournaments.results.configs import TrainingConfig
    from tournaments.results.records import CurvePoint

CHECKPOINT, BEST_CHECKPOINT = "agent.ckpt", "best.ckpt"
CURVE_CSV, CURVE_PNG, METADATA = "curve.csv", "curve.png", "agent.json"


class ShownProgress:
    """A training run's progress as its points come: the bar (episodes, or steps, of the budget) with the
    last and mean game reward, a line per evaluation, the points to TensorBoard, and ``tally`` kept at what
    is stored."""

    def __init__(
        self, config: TrainingConfig, progress: Progress, board: TensorBoardCurve | None, tally: Tally
    ) -> None:
        self.config, self.progress, self.board, self.tally = config, progress, board, tally
        self.by_steps = config.steps is not None
        self.total = config.steps if self.by_steps else config.episodes
        assert self.total is not None
        self.task = progress.add_task(escape(f"{config.learner} vs {config.opponent}"), total=self.total)
        self.rewards: list[float] = []

    def started(self, curve: list[CurvePoint]) -> None:
        """The curve already stored: a line saying so, and the bar where it stands."""
        trained = [point for point in curve if point.kind == "train"]
        if trained:
            console.print(f"resuming: {len(trained)} episodes, {trained[-1].step} steps already stored")
        self.rewards.extend(point.game_reward for point in trained)
        done = stored_of(curve, self.by_steps)
        self.progress.update(self.task, completed=done)
        self.tally.started(done, self.total)

    def add(self, point: CurvePoint) -> None:
        """A new point: an evaluation's line, or the bar moved on."""
        config = self.config
        if self.board is not None:
            self.board.add(point)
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
        self.rewards.append(point.game_reward)
        mean = sum(self.rewards) / len(self.rewards)
        description = escape(f"{config.learner} vs {config.opponent}: last {point.game_reward:+.0f}, mean {mean:+.2f}")
        self.tally.stored = point.step if self.by_steps else point.episode
        self.progress.update(self.task, completed=self.tally.stored, description=description)


def stored_of(curve: list[CurvePoint], by_steps: bool) -> int:
    """How much of its budget a run's stored ``curve`` holds: its training games, or its env steps."""
    trained = [point for point in curve if point.kind == "train"]
    return (trained[-1].step if by_steps else len(trained)) if trained else 0


def write_outputs(out: Path, run: TrainingRun, quiet: bool = False) -> None:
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
    write_json(out / METADATA, metadata(run))
    if quiet:
        return
    trained = [point for point in run.curve if point.kind == "train"]
    mean = sum(point.game_reward for point in trained) / max(1, len(trained))
    stats = ", ".join(f"{name}={value:.4g}" for name, value in trained[-1].stats.items()) if trained else "none"
    console.print(f"mean game reward {mean:+.2f} over {len(trained)} episodes; stats after the last: {stats}")
    names = (CHECKPOINT, BEST_CHECKPOINT, CURVE_CSV, CURVE_PNG, METADATA)
    files = ", ".join(name for name in names if (out / name).exists())
    trained_spec = (
        f"AGENT@{out / CHECKPOINT}"
        if run.training is None
        else str(replace(parse_spec(run.training.config.learner), checkpoint=str(out / CHECKPOINT)))
    )
    console.print(f"wrote {files} in {out} (load with {trained_spec})", soft_wrap=True)


def metadata(run: TrainingRun) -> dict[str, Any]:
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
