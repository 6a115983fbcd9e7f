"""Several games at once, for a learner that acts on a batch: each step every game in progress steps its own
env, and each side acts for all of those games in one call.

A DQN spends most of a step of one game (outside its updates) on fixed per-call overhead, so it acts on a
batch instead (:meth:`~agents.dqn.player.DQNPlayer.batch`), and :func:`play_seated_games` plays its games
in the game loop's slots (:func:`~tournaments.play.game.game_loop`), one game after the other in each:
what each game sees is what :func:`~tournaments.play.game.play_game` would show it. Every game seats the
learner on a side of its own against an opponent of its own (:class:`~tournaments.play.players.Seated`):
a league's games, from either seat, against a pool. A game starts with ``env.reset(seed=seed,
options=options)`` and each side reset with the seed :func:`~tournaments.play.game.agent_seeds` gives. An
opponent without a batch of its own plays through :class:`~tournaments.play.players.OnePerGame`, one
instance per slot (a scripted opponent keeps per-game state). The envs are an
:class:`~tournaments.play.env_batch.EnvBatch`: in this process, or in a worker process that steps one group
of the games while the players learn from and act for another. A league whose pool holds the Atari CPU
plays its games against the CPU beside the others, each slot a :class:`~tournaments.play.envs.LeagueCourt`:
a game against the CPU is reset onto its court, and the left seat, the ROM's, is :data:`ATARI_CPU`'s.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

from agents.base import Agent, Transition
from arena.core.sides import Side, other_side
from arena.worlds.pong.actions import STAY
from tournaments.play.env_batch import EnvBatch
from tournaments.play.envs import COURT, CPU_COURT
from tournaments.play.game import GameCallback, GameStart, StepCallback, agent_seeds, game_loop
from tournaments.play.players import GameBatch, Seated


@runtime_checkable
class BatchActing(Protocol):
    """A player that acts in many games at once (DQN)."""

    def batch(self, envs: int) -> GameBatch: ...


def batch_of(agent: Agent, envs: int) -> GameBatch:
    """``agent`` acting in ``envs`` games at once; a :class:`TypeError` for a player that acts in one."""
    if not isinstance(agent, BatchActing):
        raise TypeError(f"{agent.name!r} does not act in several games at once")
    return agent.batch(envs)


class _AtariCPUSeat:
    """The left seat of a game on the Atari CPU's court (:class:`~tournaments.play.envs.CPUCourt`): the ROM
    plays it, so the move given here is never played; it learns nothing and keeps no statistics."""

    training = False

    def reset(self, env: int, seed: int | None) -> None:
        pass

    def act(self, envs: Sequence[int], observations: Sequence[Any]) -> list[int]:
        return [STAY] * len(envs)

    def learn(self, envs: Sequence[int], transitions: Sequence[Transition]) -> None:
        pass

    def stats(self, env: int) -> dict[str, float]:
        return {}


ATARI_CPU: GameBatch = _AtariCPUSeat()


@dataclass(frozen=True)
class Seating:
    """How a game of a batch starts: the env's reset with ``seed`` and ``options`` (an opening), the
    learner on ``side`` and ``opponent`` on the other (None: the Atari CPU, the env's own)."""

    seed: int
    options: dict[str, Any] | None
    side: Side
    opponent: GameBatch | None


# (games started so far, env steps of all games so far) -> how the next game starts, None: start no more
NextSeating = Callable[[int, int], Seating | None]


def play_seated_games(
    envs: EnvBatch,
    sides: tuple[Side, ...],
    learner: GameBatch,
    next_seating: NextSeating,
    on_game: GameCallback,
    on_step: StepCallback | None = None,
    groups: int = 1,
) -> int:
    """:func:`~tournaments.play.game.game_loop` in all slots of ``envs`` until ``next_seating`` (asked for each
    start) starts no more and every game has ended; the env steps played. Game ``i`` (in the order started)
    is ``next_seating(i, steps played so far)``: ``learner`` (acting on the batch) on its side and its
    opponent on the other, each reset as :func:`~tournaments.play.game.play_game` resets a game's sides,
    the learner first (``agent_seeds``' first seed, the opponent the second). ``sides`` are those the envs
    let players control: the right alone in envs of Pong against the Atari CPU (whose games have no
    opponent to seat), both in Pong's arena and in :class:`~tournaments.play.envs.LeagueCourt` slots, where a
    seating without an opponent is a game on the CPU's court, :data:`ATARI_CPU` in its left seat (and the
    learner on the right); ``on_game``, ``on_step`` and ``groups`` are the loop's."""
    seats = {side: Seated(len(envs)) for side in sides}

    def next_game(slot: int, begun: int, total: int) -> GameStart | None:
        seating = next_seating(begun, total)
        if seating is None:
            return None
        seated = {seating.side: learner}
        options = seating.options
        if seating.opponent is not None:
            seated[other_side(seating.side)] = seating.opponent
        elif len(sides) == 2:
            if seating.side != "right":
                raise ValueError("the Atari CPU plays the left paddle: its opponent is seated on the right")
            seats["left"].seat(slot, ATARI_CPU)
            options = {**(options or {}), COURT: CPU_COURT}
        for side, player in seated.items():
            seats[side].seat(slot, player)
        return GameStart(seating.seed, options, agent_seeds(seating.seed, seated))

    return game_loop(envs, seats, next_game, on_game, on_step, groups)
