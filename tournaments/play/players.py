"""The sides of the game loop (:func:`~tournaments.play.game.game_loop`): what plays one side of the games
in its slots (:class:`GameBatch`), players that act one game at a time (:class:`OnePerGame`), a side whose
player changes from game to game (:class:`Seated`: a league's learner and opponents, on either side), and one
player checked and timed as a tournament's match needs it (:class:`CheckedPlayer`): its every answer an action
of the env's action space, each call of ``act()`` and the whole match within their :class:`Limits`, and
whatever goes wrong one :class:`PlayerError`.
"""

from __future__ import annotations

import math
import numbers
import signal
import threading
import time
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from types import FrameType
from typing import Any, Protocol

from agents.base import Agent, Transition
from arena.core.errors import shortened
from arena.core.sides import Side

DEFAULT_ACT_TIMEOUT_S = 30.0  # the time one call of act() may take in a tournament, by default


class PlayerError(Exception):
    """A player that broke its game: an action outside the env's action space, statistics that are not
    finite numbers, an exception (or ``SystemExit``, ``KeyboardInterrupt``) raised by its ``act()``, or a call
    of ``act()`` or a match over its time limit."""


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
def alarm_armed(limits: Limits) -> Iterator[bool]:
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


def checked_stats(who: str, stats: object) -> dict[str, float]:
    """What a player's ``stats()`` returned, ``who`` naming the player: a dict of names to finite numbers, as
    floats; anything else a :class:`PlayerError` naming the key and the value, so that nothing else is ever
    stored."""
    if not isinstance(stats, dict):
        raise PlayerError(f"{who} returned {shortened(repr(stats))} from stats(), not a dict of numbers")
    checked = {}
    for key, value in stats.items():
        if not isinstance(key, str):
            raise PlayerError(f"{who} returned the key {shortened(repr(key))} from stats(), not a name")
        if not isinstance(value, numbers.Real) or not math.isfinite(value):
            raise PlayerError(f"{who} returned {key} = {shortened(repr(value))} from stats(), not a finite number")
        checked[key] = float(value)
    return checked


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
        agent = self.agents[env]
        return checked_stats(f"player {agent.name}", agent.stats())


class Seated:
    """One side of a batch of games whose player changes from game to game: slot ``k``'s game is played on
    this side by the :class:`GameBatch` seated there (:meth:`seat`, before the game starts). A call for
    several slots is one call to each player seated in them, with its own slots in their order; a player
    learns from the slots it plays where it is training."""

    def __init__(self, envs: int) -> None:
        self.seated: list[GameBatch | None] = [None] * envs

    def seat(self, env: int, player: GameBatch) -> None:
        """``player`` plays this side of the next game in slot ``env``."""
        self.seated[env] = player

    @property
    def training(self) -> bool:
        return any(player is not None and player.training for player in self.seated)

    def reset(self, env: int, seed: int | None) -> None:
        self._at(env).reset(env, seed)

    def act(self, envs: Sequence[int], observations: Sequence[Any]) -> list[int]:
        actions = [0] * len(envs)
        for player, indices in self._by_player(envs):
            chosen = player.act([envs[i] for i in indices], [observations[i] for i in indices])
            for i, action in zip(indices, chosen, strict=True):
                actions[i] = action
        return actions

    def learn(self, envs: Sequence[int], transitions: Sequence[Transition]) -> None:
        for player, indices in self._by_player(envs):
            if player.training:
                player.learn([envs[i] for i in indices], [transitions[i] for i in indices])

    def stats(self, env: int) -> dict[str, float]:
        return self._at(env).stats(env)

    def _at(self, env: int) -> GameBatch:
        player = self.seated[env]
        if player is None:
            raise RuntimeError(f"no player is seated in slot {env}")
        return player

    def _by_player(self, envs: Sequence[int]) -> list[tuple[GameBatch, list[int]]]:
        """The players seated in ``envs``, each with the positions in ``envs`` of its slots."""
        groups: dict[int, tuple[GameBatch, list[int]]] = {}
        for i, env in enumerate(envs):
            player = self._at(env)
            groups.setdefault(id(player), (player, []))[1].append(i)
        return list(groups.values())


class CheckedPlayer(OnePerGame):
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

    def stats(self, env: int) -> dict[str, float]:
        return checked_stats(self.who, self.agents[0].stats())
