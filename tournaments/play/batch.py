"""Several games at once, for a learner that acts on a batch: each step every game in progress steps its own
env, and each side acts for all of those games in one call.

A DQN spends most of a step of one game (outside its updates) on fixed per-call overhead, so it acts on a
batch instead (:meth:`~agents.dqn.player.DQNPlayer.batch`), and :func:`play_games` plays its games in the
game loop's slots (:func:`~tournaments.play.game.game_loop`), one game after the other in each: what each
game sees is what :func:`~tournaments.play.game.play_game` would show it. A game starts with
``env.reset(seed=seed)`` and each side reset with the seed :func:`~tournaments.play.game.agent_seeds` gives. A
player without a batch of its own plays through :class:`OnePerGame`, one instance per slot (a scripted
opponent keeps per-game state). The envs are an :class:`~tournaments.play.env_batch.EnvBatch`: in this
process, or in a worker process that steps one group of the games while the players learn from and act for
another.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from contextlib import closing
from typing import Protocol, runtime_checkable

from agents import registry
from agents.base import Agent
from arena.core.seeds import derive_seed
from arena.core.sides import Side
from tournaments.play.env_batch import EnvBatch, LocalEnvs
from tournaments.play.envs import is_cpu, make_pong_env, reads_pixels
from tournaments.play.game import EndedGame, GameCallback, GameStart, StepCallback, agent_seeds, game_loop
from tournaments.play.match import GameResult, MatchResult
from tournaments.play.players import GameBatch, OnePerGame
from tournaments.play.rules import GameRules

# (games started so far, env steps of all games so far) -> the seed of the next game, None: start no more
NextSeed = Callable[[int, int], int | None]


@runtime_checkable
class BatchActing(Protocol):
    """A player that acts in many games at once (DQN)."""

    def batch(self, envs: int) -> GameBatch: ...


def pairing_batch(learner: Agent, opponent: str, envs: int) -> dict[Side, GameBatch]:
    """The sides of ``envs`` games of ``learner`` (right, acting on the batch) against ``opponent`` (left:
    one instance per slot built from its spec, none for the Atari CPU), in the order the one game loop
    seeds them."""
    if not isinstance(learner, BatchActing):
        raise TypeError(f"{learner.name!r} does not act in several games at once")
    players: dict[Side, GameBatch] = {"right": learner.batch(envs)}
    if not is_cpu(opponent):
        players["left"] = OnePerGame([registry.create(opponent) for _ in range(envs)])
    return players


def play_games(
    envs: EnvBatch,
    players: Mapping[Side, GameBatch],
    next_seed: NextSeed,
    on_game: GameCallback,
    on_step: StepCallback | None = None,
    groups: int = 1,
) -> int:
    """:func:`~tournaments.play.game.game_loop` in all slots of ``envs`` until ``next_seed`` (asked for each
    start) starts no more and every game has ended; the env steps played. Game ``i`` (in the order started)
    is seeded ``next_seed(i, steps played so far)``, and each side's player is reset for it with the seed
    :func:`~tournaments.play.game.agent_seeds` gives; ``on_game``, ``on_step`` and ``groups`` are the loop's."""

    def next_game(begun: int, total: int) -> GameStart | None:
        seed = next_seed(begun, total)
        return None if seed is None else GameStart(seed, None, agent_seeds(seed, players))

    return game_loop(envs, players, next_game, on_game, on_step, groups)


def play_batch_match(
    right: str,
    left: str,
    games: int,
    seed: int,
    agent: Agent,
    envs: int,
    rules: GameRules,
) -> MatchResult:
    """:func:`~tournaments.play.match.play_match`'s ``games`` games of ``agent`` (playing ``right``) against
    ``left`` by ``rules``, seeded the same (game ``i``: ``derive_seed(seed, i)``), played ``envs`` at a time,
    each from the power-on position (the rules' openings are not played); the games come back in the order
    of their index."""
    players = pairing_batch(agent, left, min(envs, games))
    opponents = players["left"].agents if isinstance(players.get("left"), OnePerGame) else []
    pixels = reads_pixels([agent, *opponents])
    pongs = LocalEnvs([make_pong_env(right, left, rules, pixels=pixels) for _ in range(min(envs, games))])
    results: dict[int, GameResult] = {}

    def on_game(ended: EndedGame) -> None:
        results[ended.index] = GameResult.of(ended.game)

    with closing(pongs):
        play_games(pongs, players, lambda index, _: derive_seed(seed, index) if index < games else None, on_game)
    return MatchResult(right, left, seed, [results[index] for index in sorted(results)])
