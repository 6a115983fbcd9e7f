"""Train, then evaluate: ``arena tournament --train N`` lets every learning player of a tournament learn
``N`` episodes through the one trainer (:mod:`tournaments.competitions.training`) before the frozen round
robin is played.

Each learner starts untrained (``NAME@fresh``, or the checkpoint its spec names) and learns ``N`` games
(DQN too: ``N`` games, not a number of env steps, so that every learner meets the same opponents as often)
against the Atari CPU (``vs="cpu"``) or against the pool of the tournament's other players, one per game
in turn and from both sides (``vs="pool"``), seeded with ``derive_seed(seed, "train", spec)``. Every
training run is stored in the tournament's results file as it goes, so a rerun reuses a finished run and a
killed one resumes from its last stored game. The trained learner then enters the tournament as
``NAME@FILE``, its checkpoint written (atomically) to ``<results file>.checkpoints/<digest>.ckpt``; the
file's name is the digest of the training config as the results file stores it, so rerunning the command
plays the same tournament.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from agents import registry
from agents.entrants import is_cpu
from agents.spec import AgentSpec, parse_spec
from arena.core.errors import UserError
from arena.core.files import write_bytes
from arena.core.seeds import derive_seed
from tournaments.competitions.checkpoints import checkpoint_bytes, in_results_file
from tournaments.competitions.training.config import training_config
from tournaments.competitions.training.loop import train
from tournaments.play.rules import GameRules
from tournaments.results.configs import TrainingConfig
from tournaments.results.store import ResultStore

TRAIN_VS = ("cpu", "pool")
TrainedCallback = Callable[[str, TrainingConfig, int], None]  # (player, its training, episodes already stored)


def learners(players: tuple[str, ...]) -> list[str]:
    """The players that learn (in the order given)."""
    return [player for player in players if not is_cpu(player) and registry.entry(parse_spec(player).name).cls.learns]


def entrant_training(player: str, players: tuple[str, ...], episodes: int, vs: str, seed: int,
                     rules: GameRules) -> TrainingConfig:  # fmt: skip
    """The checked training config of one learning player before the tournament: its games to the points
    and step cap of the tournament's ``rules``, otherwise by the default rules (the paper's openings, no
    sticky actions, the fair timing)."""
    if vs not in TRAIN_VS:
        raise UserError(f"--train-vs must be one of {', '.join(TRAIN_VS)}, got {vs!r}")
    if vs == "cpu":
        opponent, sides = "cpu", "right"
    else:
        opponent, sides = ",".join(other for other in players if other != player), "both"
    own = GameRules(rules.points_to_win, rules.max_steps)
    return training_config(player, opponent, episodes, None, derive_seed(seed, "train", player), own, sides=sides)


def checkpoint_folder(db: Path) -> Path:
    """The folder beside the results file that the trained entrants' checkpoints are written into."""
    return db.with_name(db.name + ".checkpoints")


def checkpoint_path(db: Path, config: TrainingConfig) -> Path:
    """Where a trained entrant's checkpoint is written, ``config`` its training as ``db`` stores it."""
    return checkpoint_folder(db) / f"{config.digest()[:16]}.ckpt"


def train_entrants(
    db: Path,
    players: tuple[str, ...],
    episodes: int,
    vs: str,
    seed: int,
    rules: GameRules,
    on_start: TrainedCallback | None = None,
) -> tuple[str, ...]:
    """Train every learning player of ``players`` (see the module docstring) by the tournament's ``rules``
    (:func:`entrant_training`) in ``db`` and return the
    players with each learner replaced by its trained checkpoint's spec. Anything but a folder where the
    checkpoints go is refused before anything is trained or written."""
    configs = {player: entrant_training(player, players, episodes, vs, seed, rules) for player in learners(players)}
    folder = checkpoint_folder(db)
    if configs and (folder.exists() or folder.is_symlink()) and not folder.is_dir():
        raise UserError(f"{folder} is in the way: --train writes the trained players' checkpoints into a folder of "
                        "that name beside the results file; move it or give another --db")  # fmt: skip
    trained = {}
    with ResultStore(db) as store:
        for player, config in configs.items():
            kept = in_results_file(config, db)
            if on_start is not None:
                stored = store.start(kept)
                on_start(player, config, sum(point.kind == "train" for point in store.curve(stored)))
            run = train(config, store)
            path = checkpoint_path(db, kept)
            path.parent.mkdir(exist_ok=True)
            write_bytes(path, checkpoint_bytes(run.learner))
            parsed = parse_spec(player)
            trained[player] = str(AgentSpec(parsed.name, parsed.params, str(path)))
    return tuple(trained.get(player, player) for player in players)
