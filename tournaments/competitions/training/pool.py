"""Whom the learner plays: the learner and its opponents, built once (:class:`TrainingPlayers`), and each
game's opponent and side (:class:`Fixture`).

**A pool of opponents** (``opponent`` a comma-separated list, e.g. ``cpu,tracker,mpc,mprl,self``): game
``i`` is played against the ``i mod n``-th opponent, and with ``sides="both"`` on the right paddle in the
even rounds through the pool and on the left in the odd ones (against every opponent but the Atari CPU,
which only plays the left paddle), so that a player whose observation is egocentric learns both sides.
The pool's players do not learn. ``self`` is a frozen snapshot of the learner, taken before every
:data:`SNAPSHOT_GAMES`-th game (self-play against its own earlier play). With one opponent (the paper's
runs) the learner plays the right paddle and the opponent learns too if it can.

**Prioritized fictitious self-play** (``sampling="pfsp"``, AlphaStar's league sampling): game ``i``'s
opponent is drawn (seeded ``derive_seed(seed, "pool", i)``) from the pool's players and a *population* of
the learner's snapshots, one taken before every :data:`SNAPSHOT_GAMES`-th game, the last
:data:`POPULATION` of them kept (``self:G``, the snapshot taken before game ``G``). Each is weighted by how
hard it is for the learner: ``(1 − x)²`` plus :data:`PFSP_FLOOR`, with ``x`` the share of the points the
learner won in its last :data:`PFSP_WINDOW` training games against it (½ before any), so the opponents it
loses to are met most and the ones it beats are still met now and then. With ``sides="both"`` the learner
plays the left paddle in the odd games (but against the Atari CPU). The weights are read from the curve,
so a resumed run draws the same opponents.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agents import registry
from agents.base import Agent
from agents.entrants import Entrant, Player, is_cpu, resolve
from agents.spec import checkpoint_from, learner_spec
from arena.core.seeds import derive_seed, seed_torch
from arena.core.sides import Side, other_side
from tournaments.competitions.checkpoints import checkpoint_bytes, restore_checkpoint
from tournaments.competitions.training.config import PFSP
from tournaments.play.batch import BatchActing
from tournaments.play.players import GameBatch, OnePerGame
from tournaments.results.configs import SELF, TrainingConfig
from tournaments.results.records import CurvePoint

SNAPSHOT_GAMES = 20  # the learner's snapshot (``self``) is retaken before every this many-th game
POPULATION = 4  # with pfsp, the learner's latest snapshots kept in the pool
PFSP_WINDOW = 8  # with pfsp, the last training games against an opponent that say how hard it is
PFSP_FLOOR = 0.05  # with pfsp, the weight of an opponent the learner always beats, so that it is not forgotten
LEARNER, OPPONENT = "right", "left"  # the checkpoint keys of the learner and of a single learning opponent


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
        flipped = config.sides == "both" and not plays_cpu(opponent) and (index // len(pool)) % 2 == 1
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


class TrainingPlayers:
    """The learner and its opponents, built once: ``opponents`` by spec (none for the Atari CPU), ``self``
    the learner's snapshot; with pfsp, ``snapshots`` the population's checkpoints by key (``self:G``),
    each played by an agent of its own. ``folder`` is the one the config's checkpoint paths are named from
    (:func:`~agents.spec.checkpoint_from`): its results file's, or the working folder's."""

    def __init__(self, config: TrainingConfig, folder: Path) -> None:
        self.folder = folder
        self.spec = learner_spec(checkpoint_from(config.learner, folder))
        registry.entry(self.spec.name)  # imports the player's module (and torch, for a network) before seeding
        self.entrants: dict[str, Entrant] = {LEARNER: resolve(str(self.spec))}  # the learner's, and the pool's
        self.entrants |= {spec: resolve(spec, folder=folder) for spec in dict.fromkeys(config.pool) if spec != SELF}
        seed_torch(config.seed)
        self.pfsp = config.sampling == PFSP
        self.learner = registry.create(self.spec)
        self.learner.training = True
        self.single = len(config.pool) == 1 and config.pool[0] != SELF
        self.opponents: dict[str, Agent] = {}
        for opponent in dict.fromkeys(config.pool):
            if not plays_cpu(opponent) and not (self.pfsp and opponent == SELF):
                agent = registry.create(self.spec) if opponent == SELF else self._entrant(opponent).create()
                agent.training = self.single and agent.learns  # the paper's runs: both learn if they can
                self.opponents[opponent] = agent
        self.takes_snapshots = SELF in config.pool
        self.snapshots: dict[str, bytes] = {}
        self.batches: dict[str, GameBatch] = {}  # the opponents of a batch of games, by key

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

    def run_agents(self) -> dict[Side, Agent]:
        """The run's agents by side: the learner, and a single opponent on the left (none for the CPU or a
        pool)."""
        single = {OPPONENT: next(iter(self.opponents.values()))} if self.single and self.opponents else {}
        return {LEARNER: self.learner, **single}

    def restore(self, checkpoint: Callable[[str], bytes | None], episode: int, where: str) -> None:
        """The players as they were after ``episode`` stored games, ``checkpoint`` the stored checkpoint of
        a key (None: none stored), kept in ``where`` (what a checkpoint that does not load is named by)."""
        for key, agent in self.kept().items():
            data = checkpoint(key)
            if data is not None:
                restore_checkpoint(agent, data, f"the checkpoint of {key!r} in {where}")
        if self.pfsp and self.takes_snapshots and episode > 0:
            for key in snapshot_keys(episode - 1):
                data = checkpoint(key)
                if data is not None:
                    self.snapshots[key] = data

    def game(self, fixture: Fixture) -> dict[Side, Agent]:
        """The sides of a game, the learner first (the order the game loop seeds them in)."""
        self._snapshot_before(fixture)
        agents = {fixture.side: self.learner}
        if not plays_cpu(fixture.opponent):
            agents[other_side(fixture.side)] = self._opponent(fixture.opponent)
        return agents

    def batch_opponent(self, fixture: Fixture, envs: int) -> GameBatch | None:
        """The opponent of ``fixture``, a game of a batch of ``envs`` slots (None: the Atari CPU): a player
        that acts on a batch (a DQN, a snapshot of one) in all slots itself, any other one instance per slot
        of its own (an evaluation between two steps of the batch plays the pool's player), each built once
        and kept while the opponent is (a snapshot while it is in the population)."""
        self._snapshot_before(fixture)
        opponent = fixture.opponent
        if plays_cpu(opponent):
            return None
        self.batches = {key: batch for key, batch in self.batches.items() if not key.startswith(f"{SELF}:")
                        or key in self.snapshots}  # fmt: skip
        if opponent not in self.batches:
            agent = self._opponent(opponent)
            self.batches[opponent] = agent.batch(envs) if isinstance(agent, BatchActing) else OnePerGame(
                [self._entrant(opponent).create() for _ in range(envs)]
            )  # fmt: skip
        return self.batches[opponent]

    def _entrant(self, opponent: str) -> Player:
        """The pool's player ``opponent`` (not the Atari CPU, nor a snapshot), resolved."""
        entrant = self.entrants[opponent]
        assert isinstance(entrant, Player)
        return entrant

    def _snapshot_before(self, fixture: Fixture) -> None:
        """The learner's snapshot, where one is due before ``fixture``'s game."""
        if self.takes_snapshots and fixture.index % SNAPSHOT_GAMES == 0:
            if self.pfsp:
                self.snapshots[f"{SELF}:{fixture.index}"] = checkpoint_bytes(self.learner)
                self.snapshots = {key: self.snapshots[key] for key in snapshot_keys(fixture.index)}
            else:
                restore_checkpoint(self.opponents[SELF], checkpoint_bytes(self.learner))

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
