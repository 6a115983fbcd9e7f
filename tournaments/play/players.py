"""The sides of the game loop (:func:`~tournaments.play.game.game_loop`): what plays one side of the games
in its slots (:class:`GameBatch`), players that act one game at a time (:class:`OnePerGame`), a side whose
player changes from game to game (:class:`Seated`: a league's learner and opponents, on either side), and one
player checked and timed as a tournament's match needs it (:class:`CheckedPlayer`): its every answer checked
(an action of the env's action space, statistics of finite numbers), each call of its ``reset()``, ``act()``,
``learn()`` and ``stats()`` and the whole match within their :class:`Limits`, and whatever goes wrong one
:class:`PlayerError`.
"""

from __future__ import annotations

import math
import numbers
import signal
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from types import FrameType
from typing import Any, Protocol, TypeVar

from agents.base import Agent, Transition
from arena.core import clock
from arena.core.errors import shortened
from arena.core.sides import Side

DEFAULT_ACT_TIMEOUT_S = 30.0  # the time one call of act() (or reset, learn, stats) may take in a tournament, by default
T = TypeVar("T")


class PlayerError(Exception):
    """A player that broke its game: an action outside the env's action space, statistics that are not
    finite numbers, an exception (or ``SystemExit``, ``KeyboardInterrupt``) raised by one of its calls, or a
    call or a match over its time limit."""


class _CallTimeout(BaseException):
    """Raised by the alarm inside a call of a player's over its limit: not an ``Exception``, so that a player
    that catches every ``Exception`` does not swallow it."""


@dataclass(frozen=True)
class Limits:
    """How long a player may take: ``act_s`` per call of its ``act()``, ``reset()``, ``learn()`` or ``stats()``
    (measured by an alarm, so that a player that never returns is stopped; only in the main thread), and a
    ``deadline`` on the running clock (:mod:`arena.core.clock`) for the whole match (checked every step); None:
    no limit. Neither counts the time the process was stopped."""

    act_s: float | None = None
    deadline: float | None = None
    match_s: float | None = None  # the limit the deadline was set from, for the message


NO_LIMITS = Limits()
CONFIRM_S = 0.05  # how long an alarm waits for a SIGCONT handled right after it (a stop it rang during)


class CallAlarm:
    """The alarm of the call being timed (``ITIMER_REAL``, SIGALRM), raising :class:`_CallTimeout` in it once
    it has run ``limit`` seconds of the running clock. A stop is seen only once it ends, and the alarm that
    rang during it is handled before the SIGCONT that ends it (signals are handled in the order of their
    numbers): an alarm that rings waits :data:`CONFIRM_S` for a SIGCONT (:meth:`continued`: the call's
    remaining time set again) before it raises."""

    def __init__(self, limit: float) -> None:
        self.limit = limit
        self.started: float | None = None  # on the running clock; None: no call is timed
        self.rang = False

    def start(self) -> None:
        self.started, self.rang = clock.running(), False
        signal.setitimer(signal.ITIMER_REAL, self.limit)

    def stop(self) -> None:
        signal.setitimer(signal.ITIMER_REAL, 0)
        self.started = None

    def ring(self, _signum: int, _frame: FrameType | None) -> None:
        if self.started is None:
            return
        if not self.rang:
            self.rang = True
            signal.setitimer(signal.ITIMER_REAL, CONFIRM_S)
            return
        raise _CallTimeout

    def continued(self) -> None:
        if self.started is None:
            return
        self.rang = False
        signal.setitimer(signal.ITIMER_REAL, max(CONFIRM_S, self.limit - (clock.running() - self.started)))


@contextmanager
def alarm_armed(limits: Limits) -> Iterator[CallAlarm | None]:
    """While the block runs: the limits stop-aware (:func:`arena.core.clock.stop_aware`) and, when a call
    limit is set and this is the main thread, SIGALRM handled by the :class:`CallAlarm` it yields (else
    None)."""
    if limits.act_s is None or threading.current_thread() is not threading.main_thread():
        with clock.stop_aware():
            yield None
        return
    alarm = CallAlarm(limits.act_s)
    previous = signal.signal(signal.SIGALRM, alarm.ring)
    try:
        with clock.stop_aware(alarm.continued):
            yield alarm
    finally:
        alarm.stop()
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
    """One agent playing one game (slot 0), every call of its ``reset()``, ``act()``, ``learn()`` and
    ``stats()`` timed against :class:`Limits` (by ``alarm``: none, no call limit), its answers checked (an
    action of the action space, statistics of finite numbers), and whatever goes wrong one
    :class:`PlayerError` naming the player, its side, the call, the step and the value."""

    def __init__(self, side: Side, agent: Agent, space: Any, limits: Limits, alarm: CallAlarm | None) -> None:
        super().__init__([agent])
        self.space, self.limits, self.alarm = space, limits, alarm
        self.who = f"{side} player {agent.name}"
        self.steps = 0  # the calls of act() so far: the game's step

    def _timed(self, call: str, step: int, run: Callable[[], T]) -> T:
        """``run()``, the player's ``call()`` at ``step``, within its limit; an exception it raises (a
        ``SystemExit`` or ``KeyboardInterrupt`` too) a :class:`PlayerError`."""
        try:
            if self.alarm is not None:
                self.alarm.start()
            try:
                return run()
            finally:
                if self.alarm is not None:
                    self.alarm.stop()
        except _CallTimeout:
            raise PlayerError(f"{self.who} took more than {self.limits.act_s:g} s in {call}() at step {step}") from None
        except (Exception, SystemExit, KeyboardInterrupt) as error:
            problem = f"{self.who} raised {type(error).__name__}: {error} in {call}() at step {step}"
            raise PlayerError(problem) from error

    def reset(self, env: int, seed: int | None) -> None:
        self._timed("reset", self.steps, lambda: self.agents[0].reset(seed))

    def act(self, envs: Sequence[int], observations: Sequence[Any]) -> list[int]:
        (observation,) = observations
        step, self.steps = self.steps, self.steps + 1
        if self.limits.deadline is not None and clock.running() > self.limits.deadline:
            raise PlayerError(f"the match ran past its limit of {self.limits.match_s:g} s at step {step}")
        action = self._timed("act", step, lambda: self.agents[0].act(observation))
        if not self.space.contains(action):
            raise PlayerError(f"{self.who} returned {action!r} at step {step}, not an action of {self.space}")
        return [int(action)]

    def learn(self, envs: Sequence[int], transitions: Sequence[Transition]) -> None:
        (transition,) = transitions
        self._timed("learn", self.steps, lambda: self.agents[0].learn(transition))

    def stats(self, env: int) -> dict[str, float]:
        return checked_stats(self.who, self._timed("stats", self.steps, self.agents[0].stats))
