"""The one trainer, for every learning player (tabular Q-L and MPRL, DQN): ``arena train``, the paper's
experiments (Figures 3 and 4) and the shipped checkpoints all learn here.

The learner plays the right paddle against an opponent (a player, or the Atari CPU) game after game
through the one game loop, learning from every step, until ``episodes`` games or ``steps`` env steps are
played (the game in progress is finished). Game ``i`` (0-based) is seeded with ``derive_seed(seed, i)``, as
game ``i`` of a match is, so a training run of N episodes plays the games of a learning match of N games.
An *episode* is one game to 21, as in the paper; the learning curve is the game reward (own points −
opponent points) per episode.

**A pool of opponents** (``opponent`` a comma-separated list, e.g. ``cpu,tracker,mpc,mprl,self``): game
``i`` is played against the ``i mod n``-th opponent, and with ``sides="both"`` on the right paddle in the
even rounds through the pool and on the left in the odd ones (against every opponent but the Atari CPU,
which only plays the left paddle), so that a player whose observation is egocentric learns both sides.
The pool's players do not learn. ``self`` is a frozen snapshot of the learner, taken before every
:data:`SNAPSHOT_GAMES`-th game (self-play against its own earlier play). Every curve point names its
opponent and the learner's side; an evaluation plays each opponent but ``self`` (alternating sides with
``"both"``), one curve point each (its ``stats`` hold ``game_reward_sd``, the games' standard deviation),
and the best learner is the one chosen on evidence: the evaluation whose mean game reward over all its
games has the highest lower 95 % confidence bound (:func:`evaluation_evidence`). With
one opponent (the paper's runs) the learner plays the right paddle and the opponent learns too if it can.

**Prioritized fictitious self-play** (``sampling="pfsp"``, AlphaStar's league sampling): game ``i``'s
opponent is drawn (seeded ``derive_seed(seed, "pool", i)``) from the pool's players and a *population* of
the learner's snapshots, one taken before every :data:`SNAPSHOT_GAMES`-th game, the last
:data:`POPULATION` of them kept (``self:G``, the snapshot taken before game ``G``). Each is weighted by how
hard it is for the learner: ``(1 − x)²`` plus :data:`PFSP_FLOOR`, with ``x`` the share of the points the
learner won in its last :data:`PFSP_WINDOW` training games against it (½ before any), so the opponents it
loses to are met most and the ones it beats are still met now and then. With ``sides="both"`` the learner
plays the left paddle in the odd games (but against the Atari CPU). The weights are read from the curve,
so a resumed run draws the same opponents.

With ``eval_every`` > 0, once the learner has played that many more env steps, at the end of the game that
crosses the mark (and at the end of training), everyone plays ``eval_games`` greedy games with learning off
(seeded ``derive_seed(seed, "eval", step)``): a curve point of kind ``eval``; the best-scoring learner is
kept as well as the last.

Every curve point is stored as it is made, with the checkpoint of each learner after it, in the results
store (:meth:`~tournaments.results.store.ResultStore.record_points`): a killed run rerun with the same
config and store goes on from its last stored game. A tabular learner resumes exactly (its Q-table is its
whole learned state and every game reseeds its random draws); a DQN resumes from its stored network and
step count, with a replay buffer refilled from then on.

``openings`` and ``sticky`` (:mod:`tournaments.play.openings`) start game ``i`` from opening ``i`` of
``derive_seed(seed, "openings")``; by default there are none, the paper's protocol.

With ``envs`` > 1 a learner that acts on a batch (DQN) plays that many games at once through
:func:`~tournaments.play.batch.play_games`, each game against an opponent of its own (so it must not
learn): the ``i``-th game started is seeded ``derive_seed(seed, i)``, a game starts while the budget (the
games started, the env steps played in all games) is not spent, and the games in progress are finished.
The curve is still one point per game, in the order the games end, at the learner's env steps summed over
all games; an evaluation is due at the end of the game that crosses the mark or that ends the run, and
plays its games ``envs`` at a time, in this process. A killed batched run resumes from its last stored
game as a fresh batch: the games that were in progress are lost, and the ``i``-th game started after the
resume is seeded ``derive_seed(seed, stored games + i)``.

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
from dataclasses import dataclass, replace
from functools import partial
from typing import Any

import numpy as np

from agents import registry
from agents.base import Agent
from agents.spec import FRESH, AgentSpec, parse_spec, split_specs
from arena.core.errors import UserError
from arena.core.seeds import derive_seed, seed_torch
from arena.core.sides import Side, other_side
from tournaments.competitions.checkpoints import checkpoint_bytes, restore_checkpoint
from tournaments.play.batch import BatchActing, EndedGame, pairing_batch, play_batch_match, play_games
from tournaments.play.env_batch import EnvBatch, LocalEnvs, WorkerEnvs
from tournaments.play.envs import check_timing, is_cpu, make_pong_env, reads_pixels
from tournaments.play.game import StepCallback, play_game
from tournaments.play.match import NO_OPENINGS, GameResult, play_match
from tournaments.play.openings import PAPER, OpeningBook
from tournaments.results.configs import TrainingConfig
from tournaments.results.records import CurvePoint
from tournaments.results.statistics import t_half_width
from tournaments.results.store import ResultStore, StoredTraining

BEST = "best"  # the checkpoint key of the best-evaluated learner
SELF = "self"  # in a pool, a frozen snapshot of the learner; also its checkpoint key
SNAPSHOT_GAMES = 20  # the learner's snapshot (``self``) is retaken before every this many-th game
SAMPLINGS = ("cycle", "pfsp")  # how a pool's opponent is chosen: in turn, or by prioritized fictitious self-play
PFSP = "pfsp"
POPULATION = 4  # with pfsp, the learner's latest snapshots kept in the pool
PFSP_WINDOW = 8  # with pfsp, the last training games against an opponent that say how hard it is
PFSP_FLOOR = 0.05  # with pfsp, the weight of an opponent the learner always beats, so that it is not forgotten
LEARNER, OPPONENT = "right", "left"  # the checkpoint keys of the learner and of a single learning opponent
SIDES_CHOICES = ("right", "both")  # where the learner plays: the right paddle, or both in turn
ENV_PROCESS_GROUPS = 2  # with the envs in a worker process, the games' groups taking turns: one steps, one learns
PointCallback = Callable[[CurvePoint], None]


class TrainingError(UserError, ValueError):
    """A training run that cannot start: a player that does not learn, a bad budget."""


def learner_spec(spec: str) -> AgentSpec:
    """The learner as it starts training: the spec's checkpoint, or else the untrained player
    (``NAME@fresh``, even for a player whose bare name plays a shipped checkpoint)."""
    parsed = parse_spec(spec)
    return parsed if parsed.checkpoint else AgentSpec(parsed.name, parsed.params, FRESH)


def _pool(opponent: str) -> list[str]:
    """The opponents of a pool spec, each checked (``self`` stands for the learner's snapshot)."""
    pool = [spec.strip() for spec in split_specs(opponent)]
    if not pool:
        raise TrainingError("give an opponent: a spec, cpu, or a comma-separated pool")
    for spec in pool:
        if spec != SELF and not is_cpu(spec):
            registry.canonical(spec)
    return pool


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
    sides: str = "right",
    openings: str = PAPER,
    sticky: float = 0.0,
    env_process: bool = False,
    timing: str = "fair",
    sampling: str = "cycle",
) -> TrainingConfig:
    """A checked config, its players in canonical spelling (:func:`agents.registry.canonical`: two
    spellings of one run are one run): the learner learns, every player builds, one budget is given and
    every count is positive, and with ``envs`` > 1 the learner acts on a batch against one opponent that does not learn
    (one per game), from the power-on position; ``env_process`` (envs in a worker) needs ``envs`` > 1;
    nothing has run yet."""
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
    if env_process and envs == 1:
        raise TrainingError("--env-process steps the envs of several games at once; give --envs above 1")
    if eval_every < 0:
        raise TrainingError(f"--eval-every must be 0 (no evaluation) or more, got {eval_every}")
    if sides not in SIDES_CHOICES:
        raise TrainingError(f"--sides must be one of {', '.join(SIDES_CHOICES)}, got {sides!r}")
    check_timing(timing)
    book = OpeningBook.parse(openings, sticky)
    pool = _pool(opponent)
    if sampling not in SAMPLINGS:
        raise TrainingError(f"--sampling must be one of {', '.join(SAMPLINGS)}, got {sampling!r}")
    if sampling == PFSP and len(pool) == 1 and pool[0] != SELF:
        raise TrainingError("--sampling pfsp draws from a pool; give two or more opponents, or self")
    built = registry.create(learner_spec(learner))
    if envs > 1:
        rival = None if is_cpu(pool[0]) or pool[0] == SELF else registry.create(pool[0])
        if not isinstance(built, BatchActing):
            raise TrainingError(f"{entry.name!r} plays one game at a time; --envs above 1 needs a learner like dqn")
        if len(pool) > 1 or pool[0] == SELF or sides != "right" or book != NO_OPENINGS or sampling == PFSP:
            raise TrainingError("--envs above 1 plays one opponent from the right, without openings; use --envs 1")
        if rival is not None and rival.learns:
            raise TrainingError(
                f"{rival.name!r} learns; --envs above 1 needs an opponent that does not (cpu, tracker...)"
            )
    return TrainingConfig(
        registry.canonical(learner), ",".join(spec if spec == SELF else registry.canonical(spec) for spec in pool),
        episodes, steps, seed, points_to_win, max_steps, eval_every, eval_games, envs,
        None if sides == "right" else sides,
        None if book.kind == PAPER else str(book),
        book.sticky or None,
        env_process or None,
        timing,
        sampling if sampling == PFSP else None,
    )  # fmt: skip


def openings_of(config: TrainingConfig) -> OpeningBook:
    """The openings and sticky actions the config's games are played with."""
    return OpeningBook.parse(config.openings or PAPER, config.sticky or 0.0)


@dataclass(frozen=True)
class Fixture:
    """Training game ``index``: whom the learner plays (a pool's spec, or with pfsp a snapshot ``self:G``)
    and from which side."""

    index: int
    opponent: str
    side: Side

    @classmethod
    def of(cls, config: TrainingConfig, index: int, curve: list[CurvePoint] | None = None) -> Fixture:
        """Game ``index``'s fixture; with pfsp drawn by the opponents' hardness in ``curve``, the run's
        points before the game."""
        pool = config.pool
        if config.sampling == PFSP:
            opponents = pfsp_opponents(config, index)
            weights = pfsp_weights(opponents, curve or [])
            rng = np.random.default_rng(derive_seed(config.seed, "pool", index))
            opponent = opponents[int(rng.choice(len(opponents), p=weights))]
            flipped = config.sides == "both" and not plays_cpu(opponent) and index % 2 == 1
            return cls(index, opponent, "left" if flipped else "right")
        opponent = pool[index % len(pool)]
        flipped = config.sides == "both" and not is_cpu(opponent) and (index // len(pool)) % 2 == 1
        return cls(index, opponent, "left" if flipped else "right")


def is_snapshot(opponent: str) -> bool:
    """A population's snapshot of the learner (``self:G``), or the cycle's moving ``self``."""
    return opponent == SELF or opponent.startswith(f"{SELF}:")


def plays_cpu(opponent: str) -> bool:
    """Whether a training game's ``opponent`` is the Atari CPU."""
    return not is_snapshot(opponent) and is_cpu(opponent)


def snapshot_keys(index: int) -> list[str]:
    """With pfsp, the snapshots in the population before game ``index``: taken before games 0,
    :data:`SNAPSHOT_GAMES`, ... up to ``index``, the last :data:`POPULATION` of them."""
    return [f"{SELF}:{game}" for game in range(0, index + 1, SNAPSHOT_GAMES)][-POPULATION:]


def pfsp_opponents(config: TrainingConfig, index: int) -> list[str]:
    """Whom game ``index`` can be played against: the pool's players, and the population for ``self``."""
    players = [spec for spec in dict.fromkeys(config.pool) if spec != SELF]
    return players + (snapshot_keys(index) if SELF in config.pool else [])


def pfsp_weights(opponents: list[str], curve: list[CurvePoint]) -> np.ndarray:
    """The sampling probabilities of ``opponents``: ``(1 − x)²`` plus :data:`PFSP_FLOOR`, ``x`` the share
    of points the learner won in its last :data:`PFSP_WINDOW` training games against each (½ before any)."""
    shares: dict[str, list[float]] = {opponent: [] for opponent in opponents}
    for point in curve:
        if point.kind == "train" and point.opponent in shares:
            total = point.points + point.opponent_points
            shares[point.opponent].append(point.points / total if total else 0.5)
    won = np.array([np.mean(shares[o][-PFSP_WINDOW:]) if shares[o] else 0.5 for o in opponents])
    weights = (1.0 - won) ** 2 + PFSP_FLOOR
    return weights / weights.sum()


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


class _Players:
    """The learner and its opponents, built once: ``opponents`` by spec (none for the Atari CPU), ``self``
    the learner's snapshot; with pfsp, ``snapshots`` the population's checkpoints by key (``self:G``),
    each played by an agent of its own."""

    def __init__(self, config: TrainingConfig) -> None:
        self.spec = learner_spec(config.learner)
        registry.entry(self.spec.name)  # imports the player's module (and torch, for a network) before seeding
        seed_torch(config.seed)
        self.pfsp = config.sampling == PFSP
        self.learner = registry.create(self.spec)
        self.learner.training = True
        self.single = len(config.pool) == 1 and config.pool[0] != SELF
        self.opponents: dict[str, Agent] = {}
        for opponent in dict.fromkeys(config.pool):
            if not is_cpu(opponent) and not (self.pfsp and opponent == SELF):
                agent = registry.create(self.spec if opponent == SELF else opponent)
                agent.training = self.single and agent.learns  # the paper's runs: both learn if they can
                self.opponents[opponent] = agent
        self.takes_snapshots = SELF in config.pool
        self.snapshots: dict[str, bytes] = {}

    def learning(self) -> dict[str, Agent]:
        """The players that learn, by checkpoint key."""
        agents = {LEARNER: self.learner}
        if self.single and self.opponents:
            opponent = next(iter(self.opponents.values()))
            if opponent.learns:
                agents[OPPONENT] = opponent
        return agents

    def kept(self) -> dict[str, Agent]:
        """The players whose checkpoints follow every stored point, by key: the learning ones and the
        cycle's snapshot."""
        snapshot = {SELF: self.opponents[SELF]} if SELF in self.opponents else {}
        return {**self.learning(), **snapshot}

    def checkpoints(self) -> dict[str, bytes]:
        return {key: checkpoint_bytes(agent) for key, agent in self.kept().items()} | self.snapshots

    def restore(self, store: ResultStore, training: StoredTraining, episode: int) -> None:
        """The players as they were after ``episode`` stored games."""
        for key, agent in self.kept().items():
            data = store.checkpoint(training.owner, key)
            if data is not None:
                restore_checkpoint(agent, data)
        if self.pfsp and self.takes_snapshots and episode > 0:
            for key in snapshot_keys(episode - 1):
                data = store.checkpoint(training.owner, key)
                if data is not None:
                    self.snapshots[key] = data

    def game(self, fixture: Fixture) -> dict[Side, Agent]:
        """The sides of a game, the learner first (the order the game loop seeds them in)."""
        if self.takes_snapshots and fixture.index % SNAPSHOT_GAMES == 0:
            if self.pfsp:
                self.snapshots[f"{SELF}:{fixture.index}"] = checkpoint_bytes(self.learner)
                self.snapshots = {key: self.snapshots[key] for key in snapshot_keys(fixture.index)}
            else:
                restore_checkpoint(self.opponents[SELF], checkpoint_bytes(self.learner))
        agents = {fixture.side: self.learner}
        if not plays_cpu(fixture.opponent):
            agents[other_side(fixture.side)] = self._opponent(fixture.opponent)
        return agents

    def _opponent(self, opponent: str) -> Agent:
        """The agent that plays ``opponent``: a pool player, or a population snapshot loaded into an agent
        of its own (kept while the snapshot is in the population)."""
        if opponent not in self.snapshots:
            return self.opponents[opponent]
        agent = self.opponents.get(opponent)
        if agent is None:
            self.opponents = {key: agent for key, agent in self.opponents.items() if not key.startswith(f"{SELF}:")
                              or key in self.snapshots}  # fmt: skip
            agent = self.opponents[opponent] = registry.create(self.spec)
            restore_checkpoint(agent, self.snapshots[opponent])
            agent.training = False
        return agent


def _mean_point(kind: str, episode: int, step: int, games: list[GameResult], side: Side, opponent: str,
                stats: dict[str, float]) -> CurvePoint:  # fmt: skip
    """A curve point of the means over ``games``, seen from ``side``."""
    n = len(games)
    return CurvePoint(
        kind,
        episode,
        step,
        sum(game.game_reward(side) for game in games) / n,
        sum(game.points[side] for game in games) / n,
        sum(game.points[other_side(side)] for game in games) / n,
        round(sum(game.steps for game in games) / n),
        any(game.truncated for game in games),
        sum(game.wall_s for game in games),
        stats,
        opponent,
        side,
    )


def evaluate(players: _Players, config: TrainingConfig, step: int, episode: int) -> list[CurvePoint]:
    """The greedy evaluation after ``step`` env steps: ``eval_games`` games with learning off against each
    opponent but ``self`` (up to ``envs`` at a time), a curve point each of their means; with
    ``sides="both"``, game ``j`` against a player is played from the left when ``j`` is odd."""
    learning = {agent: agent.training for agent in (players.learner, *players.opponents.values())}
    for agent in learning:
        agent.training = False
    seed = derive_seed(config.seed, "eval", step)
    points = []
    try:
        for opponent in dict.fromkeys(config.pool):
            if opponent == SELF:
                continue
            if config.envs > 1:
                games = play_batch_match(
                    config.learner, opponent, config.eval_games, seed, players.learner, config.envs,
                    config.points_to_win, config.max_steps, config.arena_timing,
                ).games  # fmt: skip
                stats = games[-1].stats.get("right", {}) | _spread(games)
                points.append(_mean_point("eval", episode, step, games, "right", opponent, stats))
                continue
            both = config.sides == "both" and not is_cpu(opponent)
            agents = {"right": players.learner, **({} if is_cpu(opponent) else {"left": players.opponents[opponent]})}
            games = [] if both else play_match(
                config.learner, opponent, config.eval_games, seed, points_to_win=config.points_to_win,
                max_steps=config.max_steps, agents=agents, timing=config.arena_timing,
            ).games  # fmt: skip
            for j in range(config.eval_games if both else 0):
                side: Side = "left" if both and j % 2 == 1 else "right"
                agents = {side: players.learner}
                if not is_cpu(opponent):
                    agents[other_side(side)] = players.opponents[opponent]
                right, left = (config.learner, opponent) if side == "right" else (opponent, config.learner)
                game = play_match(
                    right, left, 1, seed, points_to_win=config.points_to_win, max_steps=config.max_steps,
                    agents=agents, first_game=j, timing=config.arena_timing,
                ).games[0]  # fmt: skip
                games.append(_seen_from_right(game, side))
            stats = games[-1].stats.get("right", {}) | _spread(games)
            points.append(_mean_point("eval", episode, step, games, "right", opponent, stats))
            if both:
                points[-1] = replace(points[-1], side="both")
    finally:
        for agent, training in learning.items():
            agent.training = training
    return points


def _seen_from_right(game: GameResult, side: Side) -> GameResult:
    """``game`` with the learner's side called right (a left-side game mirrored)."""
    if side == "right":
        return game
    swap = {"right": "left", "left": "right"}
    return replace(
        game,
        points={swap[key]: value for key, value in game.points.items()},
        stats={swap[key]: value for key, value in game.stats.items()},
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
    on_checkpoint: Callable[[TrainingRun], None] | None = None,
    save_every: int = 0,
) -> TrainingRun:
    """Run (or resume, or read back) ``config``'s training in ``store`` (None: keep nothing but the returned
    run); see the module docstring. ``on_start`` gets the curve already stored, ``on_point`` every new
    point, ``on_step`` every step's info, and ``on_checkpoint`` the run so far after every
    ``save_every``-th training game (0: never)."""
    training = store.start_training(config) if store is not None else None
    curve = store.curve(training) if store is not None and training is not None else []
    players = _Players(config)
    best = None
    if store is not None and training is not None and curve:
        players.restore(store, training, sum(point.kind == "train" for point in curve))
        best = store.checkpoint(training.owner, BEST)
    if on_start is not None:
        on_start(curve)
    episode = sum(point.kind == "train" for point in curve)
    step = max((point.step for point in curve), default=0)
    evaluated = [point for point in curve if point.kind == "eval"]
    best_so_far = best_evaluation(evaluated, config.eval_games)
    best_reward = None if best_so_far is None else best_so_far[1]
    next_eval = _next_evaluation(config, evaluated[-1].step if evaluated else 0)

    def run_so_far() -> TrainingRun:
        return TrainingRun(training, {LEARNER: players.learner, **_opponent_side(players)}, curve, best)

    def finish(game: GameResult, steps: int, last: bool, fixture: Fixture) -> None:
        """Game ``episode + 1`` ended with the learner at ``steps`` env steps (``last``: the last of the
        run): its curve point, an evaluation if one is due, the checkpoints after them, all stored in one
        transaction."""
        nonlocal episode, step, next_eval, best_reward, best
        episode, step = episode + 1, steps
        learner_stats = game.stats[fixture.side]
        points = [_mean_point("train", episode, step, [game], fixture.side, fixture.opponent, learner_stats)]
        checkpoints = players.checkpoints() if store is not None else {}
        if config.eval_every and (step >= next_eval or last):
            next_eval = _next_evaluation(config, step)
            evaluation = evaluate(players, config, step, episode)
            points.extend(evaluation)
            reward = evaluation_evidence(evaluation, config.eval_games)
            if best_reward is None or (reward is not None and reward >= best_reward):
                best_reward = reward
                best = checkpoints[LEARNER] if store is not None else checkpoint_bytes(players.learner)
                checkpoints[BEST] = best
        if store is not None and training is not None:
            store.record_points(training, len(curve), points, checkpoints)
        curve.extend(points)
        if on_point is not None:
            for point in points:
                on_point(point)
        if on_checkpoint is not None and save_every and episode % save_every == 0:
            on_checkpoint(run_so_far())

    book = openings_of(config)
    openings_from = derive_seed(config.seed, "openings")
    envs: dict[bool, Any] = {}  # by whether the opponent is the CPU
    pixels = reads_pixels([players.learner, *players.opponents.values()])  # every opponent shares an env

    def env_for(opponent: str) -> Any:
        cpu = plays_cpu(opponent)
        if cpu not in envs:
            envs[cpu] = make_pong_env(config.learner, "cpu" if cpu else config.learner, config.points_to_win,
                                      config.max_steps,
                                      sticky=book.sticky, pixels=pixels, timing=config.arena_timing)  # fmt: skip
        return envs[cpu]

    try:
        if config.envs == 1:
            while _budget_left(config, episode, step):
                fixture = Fixture.of(config, episode, curve)
                opening = book.opening(openings_from, episode)
                played = play_game(
                    env_for(fixture.opponent), players.game(fixture), derive_seed(config.seed, episode),
                    on_step=on_step, options=None if opening is None else {"opening": opening},
                )  # fmt: skip
                game = GameResult.of(played, opening)
                finish(game, step + game.steps, not _budget_left(config, episode + 1, step + game.steps), fixture)
        else:
            _train_batched(config, players.learner, pixels, episode, step, finish, on_step)
    finally:
        for env in envs.values():
            env.close()
    return run_so_far()


def _opponent_side(players: _Players) -> dict[Side, Agent]:
    """A single opponent, as the left side of the run's agents (none for the CPU or a pool)."""
    return {OPPONENT: next(iter(players.opponents.values()))} if players.single and players.opponents else {}


def _spread(games: list[GameResult]) -> dict[str, float]:
    """``game_reward_sd``: the standard deviation of the learner's game rewards over ``games`` (0 for one)."""
    rewards = [game.game_reward("right") for game in games]
    return {"game_reward_sd": float(np.std(rewards, ddof=1)) if len(rewards) > 1 else 0.0}


def evaluation_evidence(points: list[CurvePoint], games: int) -> float | None:
    """How good one evaluation (its points, ``games`` games each) shows the learner to be: the lower 95 %
    Student-t bound of its mean game reward over all its games (None without points)."""
    if not points:
        return None
    means = np.array([point.game_reward for point in points])
    sds = np.array([point.stats["game_reward_sd"] for point in points])
    n = games * len(points)
    mean = float(means.mean())
    if n < 2:
        return mean
    variance = (float(((games - 1) * sds**2).sum()) + games * float(((means - mean) ** 2).sum())) / (n - 1)
    return mean - t_half_width(variance, n)


def best_evaluation(evaluations: list[CurvePoint], games: int) -> tuple[int, float] | None:
    """The step of the evaluation with the best evidence, and that evidence (the later of equals, the one
    the trainer keeps); None without evaluations. An evaluation is the points of one step."""
    by_step: dict[int, list[CurvePoint]] = {}
    for point in evaluations:
        by_step.setdefault(point.step, []).append(point)
    scored = [(evaluation_evidence(points, games), step) for step, points in by_step.items()]
    return max(((step, evidence) for evidence, step in scored if evidence is not None),
               key=lambda item: (item[1], item[0]), default=None)  # fmt: skip


def _train_batched(
    config: TrainingConfig,
    learner: Agent,
    pixels: bool,
    episode: int,
    step: int,
    finish: Callable[[GameResult, int, bool, Fixture], None],
    on_step: StepCallback | None,
) -> None:
    """The games from ``episode`` finished games and ``step`` env steps on, ``config.envs`` at a time, in
    their own envs (in a worker process with ``env_process``, :data:`ENV_PROCESS_GROUPS` groups taking
    turns): a game starts while the budget, counted over the games started and the steps played, is not
    spent, and the ``i``-th game started is seeded with ``derive_seed(seed, episode + i)``."""

    def next_seed(started: int, steps: int) -> int | None:
        begun = episode + started
        return derive_seed(config.seed, begun) if _budget_left(config, begun, step + steps) else None

    def on_game(ended: EndedGame) -> None:
        fixture = Fixture(episode + ended.index, config.opponent, "right")
        finish(GameResult.of(ended.game), step + ended.steps, ended.last, fixture)

    make_env = partial(
        make_pong_env, config.learner, config.opponent, config.points_to_win, config.max_steps, pixels=pixels,
        timing=config.arena_timing,
    )  # fmt: skip
    envs: EnvBatch = (
        WorkerEnvs(make_env, config.envs) if config.env_process else LocalEnvs([make_env() for _ in range(config.envs)])
    )
    players = pairing_batch(learner, config.opponent, config.envs)
    with closing(envs):
        play_games(envs, players, next_seed, on_game, on_step, ENV_PROCESS_GROUPS if config.env_process else 1)
