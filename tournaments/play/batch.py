"""Several games at once, for a learner that acts on a batch: each step every game in progress steps its own
env, and each side acts for all of those games in one call.

The one game loop (:mod:`tournaments.play.game`) plays one game a step at a time with one observation per
call; a DQN spends most of such a step (outside its updates) on fixed per-call overhead, so it acts on a
batch instead (:meth:`~agents.dqn.player.DQNPlayer.batch`). What each game sees is what the one game loop
would show it: game slot ``k`` has its own env, and a game starts there with ``env.reset(seed=seed)`` and
each side reset with the seed :func:`~tournaments.play.game.agent_seeds` gives; it ends at its own
termination or truncation, and the slot then starts the next game, if any. A player without a batch of its
own plays through :class:`OnePerGame`, one instance per slot (a scripted opponent keeps per-game state).
The envs are an :class:`~tournaments.play.env_batch.EnvBatch`: in this process, or in a worker process
that steps one group of the games while the players learn from and act for another (:func:`play_games`).

Envs whose players decide in turn (:func:`~tournaments.play.game.in_turns`) are played in that order, as the
one game loop plays them: the first side acts for the group's games, their first turns are played at once,
the second side acts on what they show it, and the step is sent; the second side learns from a step when the
next step's first turn shows it on (or when the game ends).

A game's ``wall_s`` is its share of the loop's time (each batch step's time, from acting to learning from
its results, split evenly among the games in it), so the shares of all games add up to the loop's time.
"""

from __future__ import annotations

import time
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from contextlib import closing
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

from agents import registry
from agents.base import Agent, Transition
from arena.core.seeds import derive_seed
from arena.core.sides import Side
from tournaments.play.env_batch import EnvBatch, LocalEnvs, Step
from tournaments.play.envs import is_cpu, make_pong_env, reads_pixels
from tournaments.play.game import PlayedGame, StepCallback, Waiting, agent_seeds
from tournaments.play.match import GameResult, MatchResult

# (games started so far, env steps of all games so far) -> the seed of the next game, None: start no more
NextSeed = Callable[[int, int], int | None]


@dataclass(frozen=True)
class EndedGame:
    """A game that ended in a batch."""

    index: int  # the games started before it
    game: PlayedGame
    steps: int  # the env steps of all games so far
    last: bool  # no game is in progress and none starts after it


GameCallback = Callable[[EndedGame], None]


class GameBatch(Protocol):
    """One side of the games in slots ``0..envs-1``; ``envs`` (a list of slots) names the games a call is for."""

    @property
    def training(self) -> bool: ...

    def reset(self, env: int, seed: int | None) -> None:
        """A new game starts in slot ``env``."""
        ...

    def act(self, envs: Sequence[int], observations: Sequence[Any]) -> list[int]:
        """One action for each game, on its observation."""
        ...

    def learn(self, envs: Sequence[int], transitions: Sequence[Transition]) -> None:
        """Each game's transition from the observation it was last shown."""
        ...

    def stats(self, env: int) -> dict[str, float]:
        """The statistics :meth:`~agents.base.Agent.stats` gives for the game in slot ``env``."""
        ...


@runtime_checkable
class BatchActing(Protocol):
    """A player that acts in many games at once (DQN)."""

    def batch(self, envs: int) -> GameBatch: ...


class OnePerGame:
    """Players that act one game at a time, one instance per slot."""

    def __init__(self, agents: Sequence[Agent]) -> None:
        self.agents = list(agents)

    @property
    def training(self) -> bool:
        return any(agent.training for agent in self.agents)

    def reset(self, env: int, seed: int | None) -> None:
        self.agents[env].reset(seed)

    def act(self, envs: Sequence[int], observations: Sequence[Any]) -> list[int]:
        return [self.agents[env].act(observation) for env, observation in zip(envs, observations, strict=True)]

    def learn(self, envs: Sequence[int], transitions: Sequence[Transition]) -> None:
        for env, transition in zip(envs, transitions, strict=True):
            self.agents[env].learn(transition)

    def stats(self, env: int) -> dict[str, float]:
        return self.agents[env].stats()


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


@dataclass
class _Game:
    """A game in progress in one slot; ``waiting``: the second side's last step, in turns, until it sees on
    (observation, action, reward, terminated, truncated)."""

    index: int
    observations: dict[Side, Any]
    infos: dict[Side, dict[str, Any]]
    returns: dict[Side, float]
    wall_s: float
    steps: int = 0
    stats: dict[Side, dict[str, float]] = field(default_factory=dict)
    waiting: Waiting | None = None


@dataclass(frozen=True)
class _Sent:
    """A group's env step in flight: its games' slots, each side's actions in them, and the time acting took."""

    group: int
    slots: list[int]
    actions: dict[Side, list[int]]
    act_s: float


def _transition(side: Side, game: _Game, action: int, step: Step) -> Transition:
    """``side``'s transition in ``game`` from the parallel env's return of its step."""
    observations, rewards, terminations, truncations, _ = step
    return Transition(
        game.observations[side], action, float(rewards[side]), observations[side], terminations[side], truncations[side]
    )


def _wait_to_see_on(player: GameBatch, side: Side, moves: list[tuple[_Game, int, int, Step]]) -> None:
    """The second side's step in each game (its game, slot, action and the step's results), in turns: it waits
    for the next first turn to show the side on, but for a game's last step, learned from now."""
    learned = []
    for game, slot, action, step in moves:
        observations, rewards, terminations, truncations, _ = step
        game.waiting = Waiting(
            game.observations[side], action, float(rewards[side]), terminations[side], truncations[side]
        )
        if any(terminations.values()) or any(truncations.values()):
            learned.append((slot, _seen_on(game, observations[side])))
    if learned:
        player.learn([slot for slot, _ in learned], [transition for _, transition in learned])


def _seen_on(game: _Game, observation: Any) -> Transition:
    """The second side's waiting step, now that it sees ``observation``."""
    assert game.waiting is not None
    transition, game.waiting = game.waiting.seen(observation), None
    return transition


def play_games(
    envs: EnvBatch,
    players: Mapping[Side, GameBatch],
    next_seed: NextSeed,
    on_game: GameCallback,
    on_step: StepCallback | None = None,
    groups: int = 1,
) -> int:
    """Play games in all slots of ``envs`` at once until ``next_seed`` starts no more and every game has
    ended; the env steps played. Each slot starts a game, and the next as soon as that one ends, before
    ``on_game`` has it (games ending in the same step come in slot order), so that ``on_game`` knows which
    is the last; ``next_seed`` is asked for each start. ``on_step`` gets every step's info of the
    right-hand side.

    The slots are split into ``groups`` groups, consecutive slots each, that take turns; each turn, the
    players learn from a group's step, its ended games are replaced, and the players act for its games,
    whose step is sent. With one group every step is one batch of all games; with two and envs in a worker
    (:class:`~tournaments.play.env_batch.WorkerEnvs`), one group's envs step while the players learn from
    and act for the other's, and each group's games are still played one step after the other, acting on
    what the players learned from every step taken before."""
    if groups < 1:
        raise ValueError(f"groups must be at least 1, got {groups}")
    games: dict[int, _Game] = {}
    turns = envs.turn_order
    total = begun = 0
    members = [range(group * len(envs) // groups, (group + 1) * len(envs) // groups) for group in range(groups)]
    in_flight: deque[_Sent] = deque()

    def start(slot: int) -> None:
        nonlocal begun
        started = time.perf_counter()
        seed = next_seed(begun, total)
        if seed is None:
            return
        observations, infos = envs.reset(slot, seed)
        for side, agent_seed in agent_seeds(seed, players).items():
            players[side].reset(slot, agent_seed)
        games[slot] = _Game(begun, observations, infos, dict.fromkeys(players, 0.0), time.perf_counter() - started)
        begun += 1

    def act(side: Side, slots: list[int]) -> list[int]:
        return players[side].act(slots, [games[slot].observations[side] for slot in slots])

    def send(group: int) -> None:
        """The players act for the group's games in progress (in turns: the first side, whose turns are
        played, then the second), and their env step is sent (none: nothing)."""
        started = time.perf_counter()
        slots = [slot for slot in members[group] if slot in games]
        if not slots:
            return
        if turns is None:
            actions = {side: act(side, slots) for side in players}
        else:
            first, second = turns
            actions = {first: act(first, slots)}
            for slot, observation in zip(slots, envs.first_turn(slots, actions[first]), strict=True):
                games[slot].observations[second] = observation
            seen = [slot for slot in slots if games[slot].waiting is not None]
            if seen:
                transitions = [_seen_on(games[slot], games[slot].observations[second]) for slot in seen]
                players[second].learn(seen, transitions)
            actions[second] = act(second, slots)
        envs.step_async(slots, [{side: actions[side][k] for side in players} for k in range(len(slots))])
        in_flight.append(_Sent(group, slots, actions, time.perf_counter() - started))

    for slot in range(len(envs)):
        start(slot)
    for group in range(groups):
        send(group)
    while in_flight:
        sent = in_flight.popleft()
        started = time.perf_counter()
        stepped = envs.step_wait()
        slots = sent.slots
        total += len(slots)
        for side, player in players.items():
            if not player.training:
                continue
            moves = zip(slots, sent.actions[side], stepped, strict=True)
            if turns is not None and side == turns[1]:
                _wait_to_see_on(player, side, [(games[slot], slot, action, step) for slot, action, step in moves])
                continue
            player.learn(slots, [_transition(side, games[slot], action, step) for slot, action, step in moves])
        share = (sent.act_s + time.perf_counter() - started) / len(slots)
        ended = []
        for slot, (observations, rewards, terminations, truncations, infos) in zip(slots, stepped, strict=True):
            game = games[slot]
            game.observations, game.infos = observations, infos
            game.steps += 1
            game.wall_s += share
            for side in players:
                game.returns[side] += float(rewards[side])
            if on_step is not None:
                on_step(infos["right"])
            if any(terminations.values()) or any(truncations.values()):
                game.stats = {side: player.stats(slot) for side, player in players.items()}
                ended.append(slot)
        for slot in ended:
            game = games.pop(slot)
            start(slot)
            played = PlayedGame(
                game.steps, game.returns, {side: game.infos[side] for side in players}, game.stats, game.wall_s
            )
            on_game(EndedGame(game.index, played, total, last=not games))
        send(sent.group)
    return total


def play_batch_match(
    right: str,
    left: str,
    games: int,
    seed: int,
    agent: Agent,
    envs: int,
    points_to_win: int,
    max_steps: int,
    timing: str = "fair",
) -> MatchResult:
    """:func:`~tournaments.play.match.play_match`'s ``games`` games of ``agent`` (playing ``right``) against
    ``left``, seeded the same (game ``i``: ``derive_seed(seed, i)``), played ``envs`` at a time; the games
    come back in the order of their index."""
    players = pairing_batch(agent, left, min(envs, games))
    opponents = players["left"].agents if isinstance(players.get("left"), OnePerGame) else []
    pixels = reads_pixels([agent, *opponents])
    pongs = LocalEnvs(
        [
            make_pong_env(right, left, points_to_win, max_steps, pixels=pixels, timing=timing)
            for _ in range(min(envs, games))
        ]
    )
    results: dict[int, GameResult] = {}

    def on_game(ended: EndedGame) -> None:
        results[ended.index] = GameResult.of(ended.game)

    with closing(pongs):
        play_games(pongs, players, lambda index, _: derive_seed(seed, index) if index < games else None, on_game)
    return MatchResult(right, left, seed, [results[index] for index in sorted(results)])
