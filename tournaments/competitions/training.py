"""The one trainer, for every learning player (tabular Q-L and MPRL, DQN): ``arena train``, the paper's
experiments (Figures 3 and 4) and the shipped checkpoints all learn here.

The learner plays the right paddle against an opponent (a player, or the Atari CPU) game after game
through the one game loop, learning from every step, until ``episodes`` games or ``steps`` env steps are
played (the game in progress is finished). Game ``i`` (0-based) is seeded with ``derive_seed(seed, i)``, as
game ``i`` of a match is, so a training run of N episodes plays the games of a learning match of N games.
An *episode* is one game to 21, as in the paper; the learning curve is the game reward (own points −
opponent points) per episode.

With ``eval_every`` > 0, once the learner has played that many more env steps, at the end of the game that
crosses the mark (and at the end of training), everyone plays ``eval_games`` greedy games with learning off
(seeded ``derive_seed(seed, "eval", step)``): a curve point of kind ``eval``; the best-scoring learner is
kept as well as the last.

Every curve point is stored as it is made, with the checkpoint of each learner after it, in the results
store (:meth:`~tournaments.results.store.ResultStore.record_points`): a killed run rerun with the same
config and store goes on from its last stored game. A tabular learner resumes exactly (its Q-table is its
whole learned state and every game reseeds its random draws); a DQN resumes from its stored network and
step count, with a replay buffer refilled from then on.

With ``envs`` > 1 a learner that acts on a batch (DQN) plays that many games at once through
:func:`~tournaments.play.batch.play_games`, each game against an opponent of its own (so it must not
learn): the ``i``-th game started is seeded ``derive_seed(seed, i)``, a game starts while the budget (the
games started, the env steps played in all games) is not spent, and the games in progress are finished.
The curve is still one point per game, in the order the games end, at the learner's env steps summed over
all games; an evaluation is due at the end of the game that crosses the mark or that ends the run, and
plays its games ``envs`` at a time. A killed batched run resumes from its last stored game as a fresh batch:
the games that were in progress are lost, and the ``i``-th game started after the resume is seeded
``derive_seed(seed, stored games + i)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from agents import registry
from agents.base import Agent
from agents.spec import FRESH, AgentSpec, parse_spec
from arena.core.errors import UserError
from arena.core.seeds import derive_seed, seed_torch
from arena.core.sides import Side
from tournaments.competitions.checkpoints import checkpoint_bytes, restore_checkpoint
from tournaments.play.batch import BatchActing, pairing_batch, play_batch_match, play_games
from tournaments.play.envs import is_cpu, make_pong_env
from tournaments.play.game import StepCallback, play_game
from tournaments.play.match import GameResult, play_match
from tournaments.results.configs import TrainingConfig
from tournaments.results.records import CurvePoint
from tournaments.results.store import ResultStore, StoredTraining

BEST = "best"  # the checkpoint key of the best-evaluated learner
PointCallback = Callable[[CurvePoint], None]


class TrainingError(UserError, ValueError):
    """A training run that cannot start: a player that does not learn, a bad budget."""


def learner_spec(spec: str) -> AgentSpec:
    """The learner as it starts training: the spec's checkpoint, or else the untrained player
    (``NAME@fresh``, even for a player whose bare name plays a shipped checkpoint)."""
    parsed = parse_spec(spec)
    return parsed if parsed.checkpoint else AgentSpec(parsed.name, parsed.params, FRESH)


def training_config(
    learner: str,
    opponent: str,
    episodes: int | None,
    steps: int | None,
    seed: int,
    points_to_win: int = 21,
    max_steps: int = 20_000,
    eval_every: int = 0,
    eval_games: int = 3,
    envs: int = 1,
) -> TrainingConfig:
    """A checked config: the learner learns, both players build, one budget is given and every count is
    positive, and with ``envs`` > 1 the learner acts on a batch against an opponent that does not learn
    (one per game); nothing has run yet."""
    if is_cpu(learner):
        raise TrainingError("the Atari CPU does not learn; give a learning player as AGENT")
    entry = registry.entry(parse_spec(learner).name)
    if not entry.cls.learns:
        raise TrainingError(f"{entry.name!r} does not learn; `arena play` plays it")
    if (episodes is None) == (steps is None):
        raise TrainingError("give one budget: episodes or steps")
    for name, value in (("episodes", episodes), ("steps", steps), ("eval-games", eval_games), ("envs", envs)):
        if value is not None and value < 1:
            raise TrainingError(f"--{name} must be at least 1, got {value}")
    if eval_every < 0:
        raise TrainingError(f"--eval-every must be 0 (no evaluation) or more, got {eval_every}")
    built = registry.create(learner_spec(learner))
    rival = None if is_cpu(opponent) else registry.create(opponent)
    if envs > 1 and not isinstance(built, BatchActing):
        raise TrainingError(f"{entry.name!r} plays one game at a time; --envs above 1 needs a learner like dqn")
    if envs > 1 and rival is not None and rival.learns:
        raise TrainingError(f"{rival.name!r} learns; --envs above 1 needs an opponent that does not (cpu, tracker...)")
    return TrainingConfig(
        str(parse_spec(learner)), str(parse_spec(opponent)), episodes, steps, seed, points_to_win, max_steps,
        eval_every, eval_games, envs,
    )  # fmt: skip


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
        return self.agents["right"]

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


def _create_agents(config: TrainingConfig) -> dict[Side, Agent]:
    """The learner (fresh, see :func:`learner_spec`) and the opponent, both learning if they can."""
    spec = learner_spec(config.learner)
    registry.entry(spec.name)  # imports the player's module (and torch, for a network) before seeding
    seed_torch(config.seed)
    agents: dict[Side, Agent] = {"right": registry.create(spec)}
    if not is_cpu(config.opponent):
        agents["left"] = registry.create(config.opponent)
    for agent in agents.values():
        agent.training = agent.learns
    return agents


def _checkpoints(agents: dict[Side, Agent]) -> dict[str, bytes]:
    return {side: checkpoint_bytes(agent) for side, agent in agents.items() if agent.learns}


def evaluate(agents: dict[Side, Agent], config: TrainingConfig, step: int, episode: int) -> CurvePoint:
    """The greedy evaluation after ``step`` env steps: ``eval_games`` games with learning off (up to
    ``envs`` at a time, against opponents of their own), as one curve point of their means."""
    training = {side: agent.training for side, agent in agents.items()}
    for agent in agents.values():
        agent.training = False
    seed = derive_seed(config.seed, "eval", step)
    try:
        if config.envs == 1:
            match = play_match(
                config.learner, config.opponent, config.eval_games, seed,
                points_to_win=config.points_to_win, max_steps=config.max_steps, agents=agents,
            )  # fmt: skip
        else:
            match = play_batch_match(
                config.learner, config.opponent, config.eval_games, seed, agents["right"], config.envs,
                config.points_to_win, config.max_steps,
            )  # fmt: skip
    finally:
        for side, agent in agents.items():
            agent.training = training[side]
    games = match.games
    return CurvePoint(
        "eval",
        episode,
        step,
        sum(game.game_reward("right") for game in games) / len(games),
        sum(game.points["right"] for game in games) / len(games),
        sum(game.points["left"] for game in games) / len(games),
        round(sum(game.steps for game in games) / len(games)),
        any(game.truncated for game in games),
        sum(game.wall_s for game in games),
        games[-1].stats.get("right", {}),
    )


def _next_evaluation(config: TrainingConfig, step: int) -> int:
    """The first mark of the grid ``eval_every``, ``2·eval_every``... after ``step``."""
    return (step // config.eval_every + 1) * config.eval_every if config.eval_every else 0


def _budget_left(config: TrainingConfig, episodes: int, steps: int) -> bool:
    if config.episodes is not None:
        return episodes < config.episodes
    return steps < (config.steps or 0)


def train(
    config: TrainingConfig,
    store: ResultStore | None = None,
    on_start: Callable[[list[CurvePoint]], None] | None = None,
    on_point: PointCallback | None = None,
    on_step: StepCallback | None = None,
) -> TrainingRun:
    """Run (or resume, or read back) ``config``'s training in ``store`` (None: keep nothing but the returned
    run); see the module docstring. ``on_start`` gets the curve already stored, ``on_point`` every new
    point, ``on_step`` every step's info."""
    training = store.start_training(config) if store is not None else None
    curve = store.curve(training) if store is not None and training is not None else []
    agents = _create_agents(config)
    best = None
    if store is not None and training is not None and curve:
        for side, agent in agents.items():
            data = store.checkpoint(training.owner, side)
            if data is not None:
                restore_checkpoint(agent, data)
        best = store.checkpoint(training.owner, BEST)
    if on_start is not None:
        on_start(curve)
    episode = sum(point.kind == "train" for point in curve)
    step = max((point.step for point in curve), default=0)
    evaluated = [point for point in curve if point.kind == "eval"]
    best_reward = max((point.game_reward for point in evaluated), default=None)
    next_eval = _next_evaluation(config, evaluated[-1].step if evaluated else 0)

    def finish(game: GameResult, steps: int, last: bool) -> None:
        """Game ``episode + 1`` ended with the learner at ``steps`` env steps (``last``: the last of the
        run): its curve point, an evaluation if one is due, the checkpoints after them, all stored in one
        transaction."""
        nonlocal episode, step, next_eval, best_reward, best
        episode, step = episode + 1, steps
        points = [
            CurvePoint(
                "train", episode, step, game.game_reward("right"), game.points["right"], game.points["left"],
                game.steps, game.truncated, game.wall_s, game.stats["right"],
            )
        ]  # fmt: skip
        checkpoints = _checkpoints(agents) if store is not None else {}
        if config.eval_every and (step >= next_eval or last):
            next_eval = _next_evaluation(config, step)
            points.append(evaluate(agents, config, step, episode))
            if best_reward is None or points[-1].game_reward >= best_reward:
                best_reward = points[-1].game_reward
                best = checkpoints["right"] if store is not None else checkpoint_bytes(agents["right"])
                checkpoints[BEST] = best
        if store is not None and training is not None:
            store.record_points(training, len(curve), points, checkpoints)
        curve.extend(points)
        if on_point is not None:
            for point in points:
                on_point(point)

    envs = [make_pong_env(config.learner, config.opponent, config.points_to_win, config.max_steps)
            for _ in range(config.envs)]  # fmt: skip
    try:
        if config.envs == 1:
            while _budget_left(config, episode, step):
                game = GameResult.of(play_game(envs[0], agents, derive_seed(config.seed, episode), on_step=on_step))
                finish(game, step + game.steps, not _budget_left(config, episode + 1, step + game.steps))
        else:
            _train_batched(config, agents, envs, episode, step, finish, on_step)
    finally:
        for env in envs:
            env.close()
    return TrainingRun(training, agents, curve, best)


def _train_batched(
    config: TrainingConfig,
    agents: dict[Side, Agent],
    envs: list[Any],
    episode: int,
    step: int,
    finish: Callable[[GameResult, int, bool], None],
    on_step: StepCallback | None,
) -> None:
    """The games from ``episode`` finished games and ``step`` env steps on, ``config.envs`` at a time: a
    game starts while the budget, counted over the games started and the steps played, is not spent, and
    the ``i``-th game started is seeded with ``derive_seed(seed, episode + i)``."""

    def next_seed(started: int, steps: int) -> int | None:
        begun = episode + started
        return derive_seed(config.seed, begun) if _budget_left(config, begun, step + steps) else None

    play_games(
        envs,
        pairing_batch(agents["right"], config.opponent, config.envs),
        next_seed,
        lambda ended: finish(GameResult.of(ended.game), step + ended.steps, ended.last),
        on_step,
    )
