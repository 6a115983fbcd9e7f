"""The training games, played one by one or in a batch, each recorded as it ends (:func:`train`).

Every curve point is stored as it is made, with the checkpoint of each learner after it, in the results
store (:meth:`~tournaments.results.store.ResultStore.record_points`): a killed run rerun with the same
config and store goes on from its last stored game. A tabular learner resumes exactly (its Q-table is its
whole learned state and every game reseeds its random draws); a DQN resumes from its stored network and
step count, with a replay buffer refilled from then on.

With ``envs`` > 1 a learner that acts on a batch (DQN) plays that many games at once through
:func:`~tournaments.play.batch.play_seated_games`, each game against an opponent of its own (none of them
learns): the ``i``-th game started is game ``i`` of the run, with that game's seed ``derive_seed(seed, i)``,
opening, opponent and side (a pool's, from either seat with ``sides="both"``; with pfsp drawn by the
games that ended before it started, so the draws are not those of one game at a time). A game starts
while the budget (the games started, the env steps played in all games) is not spent, and the games in
progress are finished. A pool that holds the Atari CPU and other players plays its games against the
CPU beside the others, each slot a :class:`~tournaments.play.envs.LeagueCourt` (the CPU's game is the
one-player env's, the learner on the right); the cycle's ``self`` snapshot, retaken as a game starts,
plays on in the games in progress too. The curve is still one point per game, in the order the
games end, at the learner's env steps summed over all games; an evaluation is due at the end of the game
that crosses the mark or that ends the run, and plays its games ``envs`` at a time, in this process. A
killed batched run resumes from its last stored game as a fresh batch: the games that were in progress
are lost, and the ``i``-th game started after the resume is game ``stored games + i``.

With ``env_process`` (``arena train --envs N --env-process``) the training games' envs step in a worker
process, on another core, and the games are split into two halves (consecutive slots) that take turns:
while one half's envs step, the learner learns from the other half's last step (its replay ``extend`` and
the updates due) and acts for it. Each half's games are still played one step after the other, each act
on everything learned from the steps before, at the same update-to-data ratio; but the two halves' acts
and updates interleave otherwise than in one batch of all games, so the run's numbers are not the
in-process run's (they are, bit for bit, those of the two halves taking turns in this process).
"""

from __future__ import annotations

from collections.abc import Callable
from contextlib import closing
from dataclasses import dataclass
from functools import partial
from pathlib import Path
from typing import Any

from agents.base import Agent
from arena.core.seeds import derive_seed
from arena.core.sides import Side
from tournaments.competitions.checkpoints import checkpoint_bytes, in_results_file, warn_of_changed_checkpoints
from tournaments.competitions.training.evaluation import (
    best_evaluation,
    evaluate,
    evaluation_evidence,
    mean_point,
    next_evaluation,
)
from tournaments.competitions.training.pool import LEARNER, Fixture, TrainingPlayers, plays_cpu
from tournaments.play.batch import Seating, batch_of, play_seated_games
from tournaments.play.env_batch import EnvBatch, LocalEnvs, WorkerEnvs
from tournaments.play.envs import make_league_court, make_pong_env, reads_pixels
from tournaments.play.game import EndedGame, StepCallback, play_game
from tournaments.play.match import GameResult
from tournaments.play.openings import Opening
from tournaments.results.configs import TrainingConfig
from tournaments.results.records import CurvePoint
from tournaments.results.store import ResultStore, StoredTraining

BEST = "best"  # the checkpoint key of the best-evaluated learner
ENV_PROCESS_GROUPS = 2  # with the envs in a worker process, the games' groups taking turns: one steps, one learns
PointCallback = Callable[[CurvePoint], None]


@dataclass
class TrainingRun:
    """A finished (or resumed and finished) training run: the learners as they ended, the whole curve and
    the best-evaluated learner's checkpoint (None without evaluations)."""

    training: StoredTraining | None
    agents: dict[Side, Agent]
    curve: list[CurvePoint]
    best: bytes | None

    @property
    def learner(self) -> Agent:
        return self.agents[LEARNER]

    @property
    def episodes(self) -> int:
        return sum(point.kind == "train" for point in self.curve)

    @property
    def steps(self) -> int:
        return max((point.step for point in self.curve), default=0)

    @property
    def train_s(self) -> float:
        """Wall time of the training games (evaluations left out)."""
        return sum(point.wall_s for point in self.curve if point.kind == "train")

    @property
    def evaluations(self) -> list[CurvePoint]:
        return [point for point in self.curve if point.kind == "eval"]


@dataclass(frozen=True)
class _Listeners:
    """Whom a run tells of the points it records: ``on_point`` of every new point, ``on_checkpoint`` of the
    run so far after every ``save_every``-th training game (0: never)."""

    on_point: PointCallback | None
    on_checkpoint: Callable[[TrainingRun], None] | None
    save_every: int


class _RunInProgress:
    """A run as its games end: the curve (the stored points first), the games and env steps played, the
    next evaluation's mark and the best learner's checkpoint; :meth:`finish` records each game that ends.
    Every call to the results store of a training run is here."""

    def __init__(self, config: TrainingConfig, store: ResultStore | None, listeners: _Listeners) -> None:
        self.config, self.store, self.listeners = config, store, listeners
        self.training = store.start(config) if store is not None else None
        self.curve = store.curve(self.training) if store is not None and self.training is not None else []
        self.players = TrainingPlayers(config, Path() if store is None else store.path.absolute().parent)
        self.best: bytes | None = None
        self.episode = sum(point.kind == "train" for point in self.curve)
        if store is not None and self.training is not None and self.curve:
            self.players.restore(partial(store.checkpoint, self.training.owner), self.episode, str(store.path))
            self.best = store.checkpoint(self.training.owner, BEST)
        self.step = max((point.step for point in self.curve), default=0)
        evaluated = [point for point in self.curve if point.kind == "eval"]
        best_so_far = best_evaluation(evaluated, config.eval_games)
        self.best_evidence = None if best_so_far is None else best_so_far[1]
        self.next_eval = next_evaluation(config, evaluated[-1].step if evaluated else 0)

    def so_far(self) -> TrainingRun:
        return TrainingRun(self.training, self.players.run_agents(), self.curve, self.best)

    def finish(self, game: GameResult, steps: int, last: bool, fixture: Fixture) -> None:
        """Game ``episode + 1`` ended with the learner at ``steps`` env steps (``last``: the last of the
        run): its curve point, an evaluation if one is due, the checkpoints after them, all stored in one
        transaction."""
        config, players = self.config, self.players
        self.episode, self.step = self.episode + 1, steps
        learner_stats = game.stats[fixture.side]
        points = [mean_point("train", self.episode, steps, [game], fixture.side, fixture.opponent, learner_stats)]
        checkpoints = players.checkpoints() if self.store is not None else {}
        if config.eval_every and (steps >= self.next_eval or last):
            self.next_eval = next_evaluation(config, steps)
            evaluation = evaluate(players, config, steps, self.episode)
            points.extend(evaluation)
            evidence = evaluation_evidence(evaluation, config.eval_games)
            if self.best_evidence is None or (evidence is not None and evidence >= self.best_evidence):
                self.best_evidence = evidence
                self.best = checkpoints[LEARNER] if self.store is not None else checkpoint_bytes(players.learner)
                checkpoints[BEST] = self.best
        if self.store is not None and self.training is not None:
            self.store.record_points(self.training, len(self.curve), points, checkpoints)
        self.curve.extend(points)
        self._tell(points)

    def _tell(self, curve: list[CurvePoint]) -> None:
        """The callbacks of the curve points just recorded, and of the run so far when a save is due."""
        listeners = self.listeners
        if listeners.on_point is not None:
            for point in curve:
                listeners.on_point(point)
        if listeners.on_checkpoint is not None and listeners.save_every and self.episode % listeners.save_every == 0:
            listeners.on_checkpoint(self.so_far())


def train(
    config: TrainingConfig,
    store: ResultStore | None = None,
    on_start: Callable[[list[CurvePoint]], None] | None = None,
    on_point: PointCallback | None = None,
    on_step: StepCallback | None = None,
    on_checkpoint: Callable[[TrainingRun], None] | None = None,
    save_every: int = 0,
) -> TrainingRun:
    """Run (or resume, or read back) ``config``'s training in ``store`` (None: keep nothing but the returned
    run); see :mod:`tournaments.competitions.training` and this module. ``on_start`` gets the curve already
    stored, ``on_point`` every new point, ``on_step`` every step's info, and ``on_checkpoint`` the run so
    far after every ``save_every``-th training game (0: never). ``config``'s checkpoint paths are named
    from the working folder; ``store`` keeps it as :func:`~tournaments.competitions.checkpoints.in_results_file`
    writes it, with one warning where it holds the run but for its players' checkpoint contents."""
    if store is not None:
        config = in_results_file(config, store.path)
        warn_of_changed_checkpoints(store.trainings(), config)
    run = _RunInProgress(config, store, _Listeners(on_point, on_checkpoint, save_every))
    if on_start is not None:
        on_start(run.curve)
    pixels = reads_pixels([run.players.learner, *run.players.opponents.values()])  # every opponent shares an env
    if config.envs == 1:
        with closing(_GameEnvs(config, pixels)) as envs:
            _play_one_by_one(run, envs, on_step)
    else:
        _play_batched(run, pixels, on_step)
    return run.so_far()


class _GameEnvs:
    """The envs of a run played one game at a time, made when first needed: one against the Atari CPU,
    and one that every other opponent shares."""

    def __init__(self, config: TrainingConfig, pixels: bool) -> None:
        self.config, self.pixels = config, pixels
        self.envs: dict[bool, Any] = {}  # by whether the opponent is the CPU

    def against(self, opponent: str) -> Any:
        cpu = plays_cpu(opponent)
        if cpu not in self.envs:
            self.envs[cpu] = make_pong_env(self.config.rules, cpu, pixels=self.pixels)
        return self.envs[cpu]

    def close(self) -> None:
        for env in self.envs.values():
            env.close()


def _play_one_by_one(run: _RunInProgress, envs: _GameEnvs, on_step: StepCallback | None) -> None:
    """The run's games from where it stands, one after another, until its budget is spent."""
    config = run.config
    while _budget_left(config, run.episode, run.step):
        fixture = Fixture.of(config, run.episode, run.curve)
        opening = _opening(config, run.episode)
        played = play_game(
            envs.against(fixture.opponent), run.players.game(fixture), derive_seed(config.seed, run.episode),
            on_step=on_step, options=_options(opening),
        )  # fmt: skip
        game = GameResult.of(played, opening)
        steps = run.step + game.steps
        run.finish(game, steps, not _budget_left(config, run.episode + 1, steps), fixture)


def _opening(config: TrainingConfig, index: int) -> Opening | None:
    """Game ``index``'s opening (None: from the power-on position)."""
    return config.rules.book.opening(derive_seed(config.seed, "openings"), index)


def _options(opening: Opening | None) -> dict[str, Any] | None:
    """The env's reset options that play ``opening``."""
    return None if opening is None else {"opening": opening}


def _budget_left(config: TrainingConfig, episodes: int, steps: int) -> bool:
    if config.episodes is not None:
        return episodes < config.episodes
    return steps < (config.steps or 0)


def _play_batched(run: _RunInProgress, pixels: bool, on_step: StepCallback | None) -> None:
    """The games from where the run stands on, ``config.envs`` at a time, in their own envs (in a worker
    process with ``env_process``, :data:`ENV_PROCESS_GROUPS` groups taking turns): a game starts while the
    budget, counted over the games started and the steps played, is not spent, and the ``i``-th game
    started is game ``episode + i`` of the run (``episode`` the games finished before): its seed, opening
    and fixture (:class:`~tournaments.competitions.training.pool.Fixture`, with pfsp drawn from the games
    ended by then) are that game's."""
    config, players, episode, step = run.config, run.players, run.episode, run.step
    begun: dict[int, tuple[Fixture, Opening | None]] = {}  # the games in progress by index

    def next_seating(started: int, steps: int) -> Seating | None:
        index = episode + started
        if not _budget_left(config, index, step + steps):
            return None
        fixture, opening = Fixture.of(config, index, run.curve), _opening(config, index)
        begun[index] = fixture, opening
        opponent = players.batch_opponent(fixture, config.envs)
        return Seating(derive_seed(config.seed, index), _options(opening), fixture.side, opponent)

    def on_game(ended: EndedGame) -> None:
        fixture, opening = begun.pop(episode + ended.index)
        run.finish(GameResult.of(ended.game, opening), step + ended.steps, ended.last, fixture)

    cpu = [plays_cpu(opponent) for opponent in dict.fromkeys(config.pool)]
    if any(cpu) and not all(cpu):
        make_env: Callable[[], Any] = partial(make_league_court, config.rules, pixels=pixels)
    else:
        make_env = partial(make_pong_env, config.rules, all(cpu), pixels=pixels)
    envs: EnvBatch = (
        WorkerEnvs(make_env, config.envs) if config.env_process else LocalEnvs([make_env() for _ in range(config.envs)])
    )
    sides: tuple[Side, ...] = ("right",) if all(cpu) else ("right", "left")
    with closing(envs):
        play_seated_games(envs, sides, batch_of(players.learner, config.envs), next_seating, on_game, on_step,
                          ENV_PROCESS_GROUPS if config.env_process else 1)  # fmt: skip
