"""A learning curve as TensorBoard event files (``arena train --tensorboard DIR``; needs the
``tensorboard`` package, the ``tensorboard`` extra): every training game's game reward and the learner's
statistics under ``train/``, every evaluation under ``eval/<opponent>``, each at the learner's env steps
so far, so that ``tensorboard --logdir DIR`` draws the curve while the run goes on."""

from __future__ import annotations

from pathlib import Path
from types import TracebackType

from arena.core.errors import UserError
from tournaments.results.records import CurvePoint


class TensorBoardCurve:
    """Writes curve points to ``folder`` through ``torch.utils.tensorboard.SummaryWriter``."""

    def __init__(self, folder: Path) -> None:
        try:
            from torch.utils.tensorboard import SummaryWriter
        except ImportError:
            raise UserError(
                "--tensorboard needs the tensorboard package: pip install 'mprl-arena[tensorboard]'"
            ) from None
        self.writer = SummaryWriter(log_dir=str(folder))

    def add(self, point: CurvePoint) -> None:
        if point.kind == "eval":
            self.writer.add_scalar(f"eval/{point.opponent or 'opponent'}", point.game_reward, point.step)
            return
        self.writer.add_scalar("train/game_reward", point.game_reward, point.step)
        for name, value in point.stats.items():
            self.writer.add_scalar(f"train/{name}", float(value), point.step)
        self.writer.flush()

    def __enter__(self) -> TensorBoardCurve:
        return self

    def __exit__(self, *_exc: type[BaseException] | BaseException | TracebackType | None) -> None:
        self.writer.close()
