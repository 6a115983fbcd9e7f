"""The game loop: every game of every world, every competition, trainer and benchmark runs here
(:func:`game_loop`), in game slots that each play one game after the other. Its two callers are
:func:`play_game`, one game in one slot, and :func:`~tournaments.play.batch.play_games`, several games at once
for a learner that acts on a batch.

A *game* is one episode of a parallel env (PettingZoo's ``ParallelEnv`` API: dicts keyed by side): Pong
to ``points_to_win`` between two players (:class:`~arena.worlds.pong.two_player.PongArena`), Pong against
the Atari CPU and the pendulum, both single-player Gymnasium envs seen through
:class:`~tournaments.play.envs.SinglePlayer`. Each step every side acts on its own observation in each game
(one call for all of a batch's games), the envs step once, and every side that is training learns from its
own transitions (``Agent.learn``). The two-player arena's players decide in turn under its fair timing, and
the loop plays that turn order.
"""

from __future__ import annotations

import signal
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from types import FrameType
from typing import Any, NamedTuple, Protocol

from agents.base import Agent, Transition
from arena.core.seeds import derive_seed
from arena.core.sides import Side
from tournaments.play.env_batch import EnvBatch, FrameCallback, LocalEnvs, Step

StepCallback = Callable[[dict[str, Any]], None]  # called with the right player's info after each step
DEFAULT_ACT_TIMEOUT_S = 30.0  # the time one call of act() may take in a tournament, by default


class PlayerError(Exception):
    """A player that broke its game: an action outside the env's action space, an exception (or ``SystemExit``,
    ``KeyboardInterrupt``) raised by its ``act()``, or a call of ``act()`` or a match over its time limit."""


class _ActTimeout(Exception):
    """Raised by the alarm inside a call of ``act()`` that ran past its limit."""


@dataclass(frozen=True)
class Limits:
    """How long a player may take: ``act_s`` per call of ``act()`` (measured by an alarm, so that a player
    that never returns is stopped; only in the main thread), and a ``deadline`` on the monotonic clock for the
    whole match (checked every step); None: no limit."""

    act_s: float | None = None
    deadline: float | None = None
    match_s: float | None = None  # the limit the deadline was set from, for the message


NO_LIMITS = Limits()


def _alarm(_signum: int, _frame: FrameType | None) -> None:
    raise _ActTimeout


@contextmanager
def _alarm_armed(limits: Limits) -> Iterator[bool]:
    """SIGALRM raising :class:`_ActTimeout` while the block runs, when an act limit is set and this is the
    main thread; whether it is."""
    if limits.act_s is None or threading.current_thread() is not threading.main_thread():
        yield False
        return
    previous = signal.signal(signal.SIGALRM, _alarm)
    try:
        yield True
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


def action_space(env: Any, side: Side) -> Any:
    """The action space of ``side``: a PettingZoo parallel env's ``action_space(side)``, or that of the env
    an adapter wraps (``env.env``: the single-player Gymnasium env behind
    :class:`~tournaments.play.envs.SinglePlayer`)."""
    space = getattr(env, "action_space", None)
    if space is None:
        space = env.env.action_space
    return space(side) if callable(space) else space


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


class _Checked(OnePerGame):
    """One agent playing one game (slot 0), every call of its ``act()`` timed against :class:`Limits`, its
    answer checked against the action space, and whatever goes wrong one :class:`PlayerError` naming the
    player, its side, the step and the value."""

    def __init__(self, side: Side, agent: Agent, space: Any, limits: Limits, alarmed: bool) -> None:
        super().__init__([agent])
        self.space, self.limits, self.alarmed = space, limits, alarmed
        self.who = f"{side} player {agent.name}"
        self.steps = 0  # the calls of act() so far: the game's step

    def act(self, envs: Sequence[int], observations: Sequence[Any]) -> list[int]:
        (observation,) = observations
        step, self.steps = self.steps, self.steps + 1
        if self.limits.deadline is not None and time.monotonic() > self.limits.deadline:
            raise PlayerError(f"the match ran past its limit of {self.limits.match_s:g} s at step {step}")
        try:
            if self.alarmed:
                assert self.limits.act_s is not None
                signal.setitimer(signal.ITIMER_REAL, self.limits.act_s)
            try:
                action = self.agents[0].act(observation)
            finally:
                if self.alarmed:
                    signal.setitimer(signal.ITIMER_REAL, 0)
        except _ActTimeout:
            raise PlayerError(f"{self.who} took more than {self.limits.act_s:g} s in act() at step {step}") from None
        except (Exception, SystemExit, KeyboardInterrupt) as error:
            raise PlayerError(f"{self.who} raised {type(error).__name__}: {error} in act() at step {step}") from error
        if not self.space.contains(action):
            raise PlayerError(f"{self.who} returned {action!r} at step {step}, not an action of {self.space}")
        return [int(action)]


@dataclass(frozen=True)
class PlayedGame:
    """What one game leaves behind, per side: the summed reward, the last step's info (a world's scores
    live there: Pong's points, the pendulum's violations; with the game's fingerprint where the env keeps
    one: :func:`~tournaments.play.env_batch.final_infos`) and the agent's statistics."""

    steps: int
    rewards: dict[Side, float]
    infos: dict[Side, dict[str, Any]]
    stats: dict[Side, dict[str, float]]
    wall_s: float


@dataclass(frozen=True)
class EndedGame:
    """A game that ended in the game loop."""

    index: int  # the games started before it
    game: PlayedGame
    steps: int  # the env steps of all games so far
    last: bool  # no game is in progress and none starts after it


GameCallback = Callable[[EndedGame], None]


class GameStart(NamedTuple):
    """How a game starts: the env's reset with ``seed`` and ``options`` (an opening,
    :mod:`tournaments.play.openings`), and each side's player reset with its seed in ``agent_seeds``."""

    seed: int
    options: dict[str, Any] | None
    agent_seeds: Mapping[Side, int]


# (games started so far, env steps of all games so far) -> how the next game starts, None: start no more
NextGame = Callable[[int, int], GameStart | None]


class Waiting(NamedTuple):
    """A side's step until its next observation is known (in turns, the second side's until the next first
    turn shows it the court)."""

    observation: Any
    action: int
    reward: float
    terminated: bool
    truncated: bool

    def seen(self, next_observation: Any) -> Transition:
        """The step's transition, now that ``next_observation`` is known."""
        return Transition(self.observation, self.action, self.reward, next_observation, self.terminated, self.truncated)


def agent_seeds(seed: int, agents: Mapping[Side, Any]) -> dict[Side, int]:
    """The seed each agent is reset with at the start of a game seeded ``seed``: the i-th agent's is
    ``derive_seed(seed, "agent", i)``."""
    return {side: derive_seed(seed, "agent", index) for index, side in enumerate(agents)}


def play_game(
    env: Any,
    agents: Mapping[Side, Agent],
    seed: int,
    on_frame: FrameCallback | None = None,
    on_step: StepCallback | None = None,
    seeds: Mapping[Side, int] | None = None,
    options: dict[str, Any] | None = None,
    limits: Limits = NO_LIMITS,
) -> PlayedGame:
    """One game, the game loop's one slot. ``agents`` maps the sides the env lets players control to agents;
    each is reset with ``seeds[side]`` (by default :func:`agent_seeds`). ``options`` go to the env's reset (an
    opening, :mod:`tournaments.play.openings`). ``on_frame`` gets every rendered frame (the env must render),
    ``on_step`` every step's info of the right-hand side. The env stays open.

    Every action is checked (:class:`_Checked`): a player that breaks the game raises :class:`PlayerError`,
    and so does one over ``limits``."""
    start = GameStart(seed, options, agent_seeds(seed, agents) if seeds is None else seeds)
    ended: list[EndedGame] = []
    with _alarm_armed(limits) as alarmed:
        players = {
            side: _Checked(side, agent, action_space(env, side), limits, alarmed) for side, agent in agents.items()
        }
        game_loop(LocalEnvs([env], on_frame), players, lambda begun, _: None if begun else start, ended.append, on_step)
    return ended[0].game


@dataclass
class _Game:
    """A game in progress in one slot; ``waiting``: the second side's last step, in turns, until it sees on."""

    index: int
    observations: dict[Side, Any]
    infos: dict[Side, dict[str, Any]]
    returns: dict[Side, float]
    wall_s: float
    steps: int = 0
    stats: dict[Side, dict[str, float]] = field(default_factory=dict)
    waiting: Waiting | None = None


class _Sent(NamedTuple):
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


def _wait_to_see_on(player: GameBatch, side: Side, moves: list[tuple[_Game, int, int, Step, bool]]) -> None:
    """The second side's step in each game (its game, slot, action, the step's results and whether it ended
    the game), in turns: it waits for the next first turn to show the side on, but for a game's last step,
    learned from now."""
    learned = []
    for game, slot, action, step, ended in moves:
        observations, rewards, terminations, truncations, _ = step
        game.waiting = Waiting(
            game.observations[side], action, float(rewards[side]), terminations[side], truncations[side]
        )
        if ended:
            learned.append((slot, _seen_on(game, observations[side])))
    if learned:
        player.learn([slot for slot, _ in learned], [transition for _, transition in learned])


def _seen_on(game: _Game, observation: Any) -> Transition:
    """The second side's waiting step, now that it sees ``observation``."""
    assert game.waiting is not None
    transition, game.waiting = game.waiting.seen(observation), None
    return transition


def game_loop(
    envs: EnvBatch,
    players: Mapping[Side, GameBatch],
    next_game: NextGame,
    on_game: GameCallback,
    on_step: StepCallback | None = None,
    groups: int = 1,
) -> int:
    """Play games in all slots of ``envs`` at once until ``next_game`` starts no more and every game has
    ended; the env steps played. Each slot starts a game, and the next as soon as that one ends, before
    ``on_game`` has it (games ending in the same step come in slot order), so that ``on_game`` knows which
    is the last; ``next_game`` is asked for each start. ``on_step`` gets every step's info of the
    right-hand side.

    Slot ``k``'s game starts with its env's reset and each side's reset for the slot, and ends at its own
    termination or truncation. In turns (:func:`~tournaments.play.env_batch.in_turns`) the first side acts
    for the group's games, their first turns are played, the second side acts on what they show it, and the
    step is sent. A side that is training learns from each step when its results come back, but the second
    side in turns, which learns from a step when the next step's first turn shows it on (or when the game
    ends).

    The slots are split into ``groups`` groups, consecutive slots each, that take turns; each turn, the
    players learn from a group's step, its ended games are replaced, and the players act for its games,
    whose step is sent. With one group every step is one batch of all games; with two and envs in a worker
    (:class:`~tournaments.play.env_batch.WorkerEnvs`), one group's envs step while the players learn from
    and act for the other's, and each group's games are still played one step after the other, acting on
    what the players learned from every step taken before.

    A game's ``wall_s`` is its reset's time and its share of the loop's time (each batch step's time, from
    acting to learning from its results, split evenly among the games in it)."""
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
        game = next_game(begun, total)
        if game is None:
            return
        observations, infos = envs.reset(slot, game.seed, game.options)
        for side, agent_seed in game.agent_seeds.items():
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
        group, slots, actions, act_s = in_flight.popleft()
        started = time.perf_counter()
        stepped = envs.step_wait()
        total += len(slots)
        over = [any(terminated.values()) or any(truncated.values()) for _, _, terminated, truncated, _ in stepped]
        for side, player in players.items():
            if not player.training:
                continue
            if turns is not None and side == turns[1]:
                seen = zip(slots, actions[side], stepped, over, strict=True)
                _wait_to_see_on(player, side, [(games[slot], slot, a, step, end) for slot, a, step, end in seen])
                continue
            moves = zip(slots, actions[side], stepped, strict=True)
            player.learn(slots, [_transition(side, games[slot], action, step) for slot, action, step in moves])
        share = (act_s + time.perf_counter() - started) / len(slots)
        ended = []
        for slot, (observations, rewards, _, _, infos), game_over in zip(slots, stepped, over, strict=True):
            game = games[slot]
            game.observations, game.infos = observations, infos
            game.steps += 1
            game.wall_s += share
            for side in players:
                game.returns[side] += float(rewards[side])
            if on_step is not None:
                on_step(infos["right"])
            if game_over:
                game.stats = {side: player.stats(slot) for side, player in players.items()}
                ended.append(slot)
        for slot in ended:
            game = games.pop(slot)
            start(slot)
            played = PlayedGame(
                game.steps, game.returns, {side: game.infos[side] for side in players}, game.stats, game.wall_s
            )
            on_game(EndedGame(game.index, played, total, last=not games))
        send(group)
    return total
