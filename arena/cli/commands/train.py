"""``arena train AGENT --vs OPPONENT``: any learning player (tabular Q-L, MPRL, DQN) learns online through
the one trainer (:mod:`tournaments.competitions.training`), with a live progress bar; the run is stored as
it goes in OUT/results.sqlite and the same command resumes a killed run. At the end OUT holds the learner's
checkpoint, the best-evaluated one (with evaluations), the learning curve (CSV and PNG) and their metadata."""

from __future__ import annotations

import sys
from collections.abc import Callable
from contextlib import ExitStack
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from agents import registry
from agents.spec import parse_spec
from arena.cli.commands.common import (
    SeedOption,
    Tally,
    console,
    fail,
    require_positive,
    resumable,
    rule_options,
    user_errors,
)
from arena.cli.commands.train_outputs import ShownProgress, stored_of, write_outputs
from arena.core.bounds import BOUNDS
from arena.core.folders import claim_folder

if TYPE_CHECKING:
    from tournaments.competitions.training.loop import TrainingRun
    from tournaments.play.rules import GameRules
    from tournaments.reports.tensorboard import TensorBoardCurve
    from tournaments.results.configs import TrainingConfig
    from tournaments.results.store import ResultStore

STORE = "results.sqlite"


AgentArgument = Annotated[
    str | None, typer.Argument(help="Learning player spec, e.g. mprl(h_y=6), dqn(lr=1e-3); with --resume, OUT's run's.")
]
VsOption = Annotated[
    str,
    typer.Option(
        "--vs",
        help="Opponent spec; 'cpu' for the Atari; or a pool, one per game in turn, e.g. cpu,tracker,mpc,self "
        "(self: the learner's own snapshot).",
    ),
]
EpisodesOption = Annotated[
    int | None,
    typer.Option(
        help=f"Episodes (games to --points) to learn over (default: the player's, e.g. 50); 1-{BOUNDS['episodes']}."
    ),
]
StepsOption = Annotated[
    int | None,
    typer.Option(help=f"Env steps to learn over instead of episodes (default for dqn: 500000); 1-{BOUNDS['steps']}."),
]
EvalEveryOption = Annotated[
    int | None, typer.Option(help="Env steps between greedy evaluations; 0: none (default: the player's).")
]
EvalGamesOption = Annotated[
    int,
    typer.Option(help=f"Greedy games per evaluation (per opponent), 0-{BOUNDS['eval_games']}; ≥ 1 with evaluations."),
]
SidesOption = Annotated[
    str, typer.Option(help="right: the learner plays the right paddle; both: right and left in turn.")
]
SamplingOption = Annotated[
    str,
    typer.Option(
        help="How a pool's opponent is chosen: cycle (in turn) or pfsp (prioritized fictitious self-play: drawn "
        "by how hard each is for the learner, self a population of its last snapshots)."
    ),
]
ThreadsOption = Annotated[int, typer.Option(help="Torch CPU threads for players built on torch (1 is fastest).")]
EnvsOption = Annotated[
    int, typer.Option(help="Games played at once, the learner acting in all in one call (dqn); 1: one by one.")
]
EnvProcessOption = Annotated[
    bool,
    typer.Option(
        "--env-process/--no-env-process",
        help="With --envs above 1: step the envs in a worker process on a second core (a free one: on a busy "
        "machine it is slower) while the learner learns, the games in two halves taking turns; its numbers "
        "differ from one batch's for the same seed, and the config says which it was.",
    ),
]
SaveEveryOption = Annotated[
    int, typer.Option(help="Also write the checkpoint and the curve to OUT every this many episodes; 0: at the end.")
]
TensorBoardOption = Annotated[
    Path | None, typer.Option(help="Also write the learning curve as TensorBoard event files into this folder.")
]
ResumeOption = Annotated[
    bool, typer.Option("--resume", help="Go on with the run stored in OUT (its AGENT and options), from its last game.")
]
OutOption = Annotated[
    Path, typer.Option(help="Folder for the run: new, or one this command started (it resumes there).")
]


@rule_options()
def train_command(
    agent: AgentArgument = None,
    vs: VsOption = "cpu",
    episodes: EpisodesOption = None,
    steps: StepsOption = None,
    seed: SeedOption = 0,
    eval_every: EvalEveryOption = None,
    eval_games: EvalGamesOption = 3,
    sides: SidesOption = "right",
    sampling: SamplingOption = "cycle",
    threads: ThreadsOption = 1,
    envs: EnvsOption = 1,
    env_process: EnvProcessOption = False,
    save_every: SaveEveryOption = 0,
    tensorboard: TensorBoardOption = None,
    resume: ResumeOption = False,
    out: OutOption = Path("runs/train"),
    *,
    rules: GameRules,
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

    require_positive(threads=threads)
    if save_every < 0:
        fail(f"--save-every must be 0 (at the end) or more, got {save_every}")
    with user_errors():
        if resume:
            config = _stored_config(out, agent)
        else:
            learner, episodes, steps, every = _with_player_defaults(agent, episodes, steps, eval_every)
            config = training_config(learner, vs, episodes, steps, seed, rules, every, eval_games, envs, sides,
                                     env_process, sampling)  # fmt: skip
        run = _train_in(out, config, threads, save_every, tensorboard)
    write_outputs(out, run)


def _with_player_defaults(
    agent: str | None, episodes: int | None, steps: int | None, eval_every: int | None
) -> tuple[str, int | None, int | None, int]:
    """The learner, its budget and its evaluations' spacing, each option not given the player's default
    (:attr:`~agents.base.Agent.training_defaults`)."""
    if agent is None:
        fail("give the learning player AGENT, or --resume to go on with the run in --out")
    defaults = registry.entry(parse_spec(agent).name).cls.training_defaults
    if episodes is None and steps is None:
        episodes, steps = defaults.get("episodes"), defaults.get("steps")
    return agent, episodes, steps, defaults.get("eval_every", 0) if eval_every is None else eval_every


def _train_in(
    out: Path, config: TrainingConfig, threads: int, save_every: int, tensorboard: Path | None
) -> TrainingRun:
    """The run trained (or resumed, or read back) in OUT's results file, once OUT is claimed for it, with
    ``threads`` torch threads, the outputs written every ``save_every`` episodes and the curve to
    ``tensorboard`` (where given)."""
    from tournaments.competitions.checkpoints import in_results_file
    from tournaments.reports.tensorboard import TensorBoardCurve
    from tournaments.results.store import ResultStore

    _set_torch_threads(threads)
    store_path = _training_folder(out, in_results_file(config, out / STORE))
    by_steps = config.steps is not None
    tally = Tally("steps" if by_steps else "episodes", recount=partial(_stored, store_path, by_steps))
    with resumable(tally, store_path), ResultStore(store_path) as store, ExitStack() as logs:
        board = logs.enter_context(TensorBoardCurve(tensorboard)) if tensorboard is not None else None
        return _train_with_progress(
            config, store, lambda so_far: write_outputs(out, so_far, quiet=True), save_every, board, tally
        )


def _stored(store: Path, by_steps: bool) -> int:
    """How much of its budget the run in results file ``store`` holds (0 before the file is made)."""
    from tournaments.results.store import ResultStore

    if not store.is_file():
        return 0
    with ResultStore(store, readonly=True) as existing:
        runs = existing.trainings()
        return stored_of(existing.curve(runs[-1]), by_steps) if runs else 0


def _stored_config(out: Path, agent: str | None) -> TrainingConfig:
    """The config of the run ``--resume`` goes on with: the latest in OUT's results file, its checkpoint
    paths named from the working folder."""
    from tournaments.competitions.checkpoints import from_results_file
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
    return from_results_file(held[-1].config, store)


def _set_torch_threads(threads: int) -> None:
    torch = sys.modules.get("torch")
    if torch is not None:
        torch.set_num_threads(threads)


def _training_folder(out: Path, config: TrainingConfig) -> Path:
    """OUT's results file, once OUT is claimed for this run (:func:`arena.core.folders.claim_folder`): a new or
    empty folder, or one that holds this very run; ``config`` as that file stores it. A run that OUT holds
    but for its players' checkpoint contents is another run, refused as any other."""
    from tournaments.competitions.checkpoints import changed_checkpoints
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
        changed = changed_checkpoints(configs[-1], config)
        if changed is not None:
            return (f"the checkpoint of {changed} changed since the training run in {folder} was trained: this is "
                    "another training run; choose a new --out directory")  # fmt: skip
        there, here = _flat(configs[-1].to_dict()), _flat(config.to_dict())
        changed = "; ".join(
            f"{key} {here[key]} here, {there.get(key)} there" for key in here if here[key] != there.get(key)
        )
        return f"{folder} holds another training run ({changed}); choose a new --out directory"

    claim_folder(out, "training run", config.digest(), differences)
    return store


def _flat(data: dict[str, object]) -> dict[str, object]:
    """A config's dict with its rules' fields beside the others (``max_steps``, not ``rules``)."""
    return {key: value for name, item in data.items()
            for key, value in (item.items() if isinstance(item, dict) else [(name, item)])}  # fmt: skip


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

    columns = (
        TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(), TimeRemainingColumn()
    )  # fmt: skip
    with Progress(*columns, console=console, transient=not console.is_terminal) as progress:
        shown = ShownProgress(config, progress, board, tally)
        return train(
            config, store, on_start=shown.started, on_point=shown.add, on_checkpoint=on_checkpoint,
            save_every=save_every,
        )  # fmt: skip
