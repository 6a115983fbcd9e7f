"""The game loop: every game of every world, every competition, trainer and benchmark runs here, one game at
a time (a learner that acts on a batch plays several at once through :mod:`tournaments.play.batch`, which
shows each game what this loop would).

A *game* is one episode of a parallel env (PettingZoo's ``ParallelEnv`` API: dicts keyed by side): Pong
to ``points_to_win`` between two players (:class:`~arena.worlds.pong.two_player.PongArena`), Pong against
the Atari CPU and the pendulum, both single-player Gymnasium envs seen through
:class:`~tournaments.play.envs.SinglePlayer`. Each step every agent acts on its own observation, the env
steps once, and every agent that is training learns from its own transition (``Agent.learn``). The
two-player arena's players decide in turn under its fair timing, and the loop plays that turn order
(:func:`play_game`).
"""

from __future__ import annotations

import signal
import threading
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from types import FrameType
from typing import Any, NamedTuple

import numpy as np

from agents.base import Agent, Transition
from arena.core.seeds import derive_seed
from arena.core.sides import Side

FrameCallback = Callable[[np.ndarray], None]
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


class _Acting:
    """Every call of a game's players' ``act()``: timed against :class:`Limits`, its answer checked against the
    action space, and whatever goes wrong one :class:`PlayerError` naming the player, its side, the step and
    the value."""

    def __init__(self, env: Any, agents: Mapping[Side, Agent], limits: Limits, alarmed: bool) -> None:
        self.agents, self.limits, self.alarmed = agents, limits, alarmed
        self.spaces = {side: action_space(env, side) for side in agents}

    def __call__(self, side: Side, observation: Any, step: int) -> int:
        agent = self.agents[side]
        who = f"{side} player {agent.name}"
        if self.limits.deadline is not None and time.monotonic() > self.limits.deadline:
            raise PlayerError(f"the match ran past its limit of {self.limits.match_s:g} s at step {step}")
        try:
            if self.alarmed:
                assert self.limits.act_s is not None
                signal.setitimer(signal.ITIMER_REAL, self.limits.act_s)
            try:
                action = agent.act(observation)
            finally:
                if self.alarmed:
                    signal.setitimer(signal.ITIMER_REAL, 0)
        except _ActTimeout:
            raise PlayerError(f"{who} took more than {self.limits.act_s:g} s in act() at step {step}") from None
        except (Exception, SystemExit, KeyboardInterrupt) as error:
            raise PlayerError(f"{who} raised {type(error).__name__}: {error} in act() at step {step}") from error
        if not self.spaces[side].contains(action):
            raise PlayerError(f"{who} returned {action!r} at step {step}, not an action of {self.spaces[side]}")
        return int(action)


@dataclass(frozen=True)
class PlayedGame:
    """What one game leaves behind, per side: the summed reward, the last step's info (a world's scores
    live there: Pong's points, the pendulum's violations; with the game's fingerprint where the env keeps
    one: :func:`final_infos`) and the agent's statistics."""

    steps: int
    rewards: dict[Side, float]
    infos: dict[Side, dict[str, Any]]
    stats: dict[Side, dict[str, float]]
    wall_s: float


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


def agent_seeds(seed: int, agents: Mapping[Side, Agent]) -> dict[Side, int]:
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
    """One game. ``agents`` maps the sides the env lets players control to agents; each is reset with
    ``seeds[side]`` (by default :func:`agent_seeds`). ``options`` go to the env's reset (an opening,
    :mod:`tournaments.play.openings`). ``on_frame`` gets every rendered frame (the env must render),
    ``on_step`` every step's info of the right-hand side.

    An env whose players decide in turn (:func:`in_turns`) is played in its turn order: the first side acts,
    the env shows the second side the court after its first frame, the second side acts, and the step
    ends. A side learns from each step once its next observation is known: at the end of the step, or for
    the second side of a step in turns, when the next step's first turn shows it.

    Every action is checked (:class:`_Acting`): a player that breaks the game raises :class:`PlayerError`,
    and so does one over ``limits``."""
    with _alarm_armed(limits) as alarmed:
        return _play(env, agents, seed, on_frame, on_step, seeds, options, _Acting(env, agents, limits, alarmed))


def _play(
    env: Any,
    agents: Mapping[Side, Agent],
    seed: int,
    on_frame: FrameCallback | None,
    on_step: StepCallback | None,
    seeds: Mapping[Side, int] | None,
    options: dict[str, Any] | None,
    act: _Acting,
) -> PlayedGame:
    started = time.perf_counter()
    turns = in_turns(env)
    observations, infos = (env.start if turns else env.reset)(seed=seed, options=options)
    for side, agent_seed in (seeds if seeds is not None else agent_seeds(seed, agents)).items():
        agents[side].reset(agent_seed)
    if on_frame is not None:
        on_frame(env.render())
    returns = dict.fromkeys(agents, 0.0)
    learning = [side for side, agent in agents.items() if agent.training]
    waiting: dict[Side, Waiting] = {}
    first, second = env.turn_order if turns else (None, None)
    steps = 0
    while True:
        if turns:
            actions = {first: act(first, observations[first], steps)}
            observations[second] = env.first_turn(actions[first])
            if second in waiting:
                agents[second].learn(waiting.pop(second).seen(observations[second]))
            actions[second] = act(second, observations[second], steps)
            next_observations, rewards, terminations, truncations, infos = env.second_turn(actions[second])
        else:
            actions = {side: act(side, observations[side], steps) for side in agents}
            next_observations, rewards, terminations, truncations, infos = env.step(actions)
        steps += 1
        ended = any(terminations.values()) or any(truncations.values())
        for side in agents:
            returns[side] += float(rewards[side])
        for side in learning:
            reward = float(rewards[side])
            step = Waiting(observations[side], actions[side], reward, terminations[side], truncations[side])
            if turns and side == second and not ended:
                waiting[side] = step
            else:
                agents[side].learn(step.seen(next_observations[side]))
        observations = next_observations
        if on_frame is not None:
            on_frame(env.render())
        if on_step is not None:
            on_step(infos["right"])
        if ended:
            infos = final_infos(env, infos)
            break
    return PlayedGame(
        steps,
        returns,
        {side: infos[side] for side in agents},
        {side: agent.stats() for side, agent in agents.items()},
        time.perf_counter() - started,
    )


def final_infos(env: Any, infos: dict[Side, dict[str, Any]]) -> dict[Side, dict[str, Any]]:
    """A game's last infos with the game's ``fingerprint`` in each, where the env keeps one (Pong's
    ``env.fingerprint``: a text, which the env keeps out of its infos for clients that make tensors of them)."""
    fingerprint = getattr(env, "fingerprint", None)
    if fingerprint is None:
        return infos
    return {side: {**info, "fingerprint": fingerprint} for side, info in infos.items()}


def in_turns(env: Any) -> bool:
    """Whether ``env``'s players decide in turn within a step (the two-player arena's fair timing:
    :mod:`arena.worlds.pong.two_player`): it then offers ``start``, ``first_turn``, ``second_turn`` and
    ``turn_order`` beside the parallel API."""
    return bool(getattr(env, "staggered", False))
