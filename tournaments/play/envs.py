"""The env a game is played in, as the one game loop (:mod:`tournaments.play.game`) sees it: a parallel
env keyed by side. Pong between two players is the two-player arena itself; Pong against the Atari CPU
and the pendulum are single-player Gymnasium envs behind the same adapter, :class:`SinglePlayer`.

A league's batch of games holds both kinds side by side (:class:`LeagueCourt`): each slot has the
two-player arena and Pong against the Atari CPU in the arena's shape (:class:`CPUCourt`), and each game's
reset says which it is played on."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import gymnasium as gym
import numpy as np

from agents.base import Agent
from arena.core.sides import Side
from arena.worlds.pendulum.env import CartPendulum
from arena.worlds.pendulum.physics import DEFAULT_MAX_STEPS as PENDULUM_MAX_STEPS
from arena.worlds.pong.two_player import PongArena
from arena.worlds.pong.vs_cpu import PongVsCPU
from tournaments.play.rules import GameRules


class SinglePlayer:
    """A single-player Gymnasium env as a one-agent parallel env whose agent is ``"right"``: a step takes
    ``{"right": action}``, and anything else is a ``ValueError`` (the env checks the action itself)."""

    def __init__(self, env: gym.Env) -> None:
        self.env = env

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        observation, info = self.env.reset(seed=seed, options=options)
        return {"right": observation}, {"right": info}

    def step(self, actions: dict[Side, int]):
        if not isinstance(actions, dict) or len(actions) != 1 or "right" not in actions:
            raise ValueError(f"a step takes the one player's action, {{'right': a}}, got {actions!r}")
        observation, reward, terminated, truncated, info = self.env.step(actions["right"])
        return ({"right": observation}, {"right": reward}, {"right": terminated}, {"right": truncated}, {"right": info})

    def render(self) -> np.ndarray | None:
        return self.env.render()

    @property
    def fingerprint(self) -> str | None:
        """The game's fingerprint, where the env keeps one (Pong's)."""
        return getattr(self.env.unwrapped, "fingerprint", None)

    def close(self) -> None:
        self.env.close()


COURT = "court"  # the reset option of a LeagueCourt that names the court a game is played on
CPU_COURT, ARENA_COURT = "cpu", "arena"


class CPUCourt:
    """Pong against the Atari CPU in the two-player arena's shape: the right player's game is exactly
    :class:`~arena.worlds.pong.vs_cpu.PongVsCPU`'s, and the left seat is the ROM's own, so a move given for
    it is not played and its observation is None. ``staggered`` as the arena it stands beside: in turns,
    :meth:`first_turn` keeps the right player's move and :meth:`second_turn` plays the step. The left
    side's reward and info are the right's seen from the left."""

    def __init__(self, env: PongVsCPU, staggered: bool) -> None:
        self.env, self.staggered, self.turn_order = env, staggered, ("right", "left")
        self._move: int | None = None

    def start(self, seed: int | None = None, options: dict[str, Any] | None = None):
        observation, info = self.env.reset(seed=seed, options=options)
        return {"right": observation}, {"right": info, "left": _mirrored(info)}

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        observations, infos = self.start(seed, options)
        return {**observations, "left": None}, infos

    def first_turn(self, action: int) -> None:
        self._move = action
        return None

    def second_turn(self, _action: int):
        move, self._move = self._move, None
        if move is None:
            raise RuntimeError("second_turn before first_turn")
        return self._play(move)

    def step(self, actions: dict[Side, int]):
        return self._play(actions["right"])

    def _play(self, action: int):
        observation, reward, terminated, truncated, info = self.env.step(action)
        return (
            {"right": observation, "left": None},
            {"right": reward, "left": -reward},
            dict.fromkeys(("right", "left"), terminated),
            dict.fromkeys(("right", "left"), truncated),
            {"right": info, "left": _mirrored(info)},
        )

    def render(self) -> np.ndarray | None:
        return self.env.render()

    @property
    def fingerprint(self) -> str:
        return self.env.fingerprint

    def close(self) -> None:
        self.env.close()


def _mirrored(info: dict[str, Any]) -> dict[str, Any]:
    """The right player's Pong info seen from the left: each player's own points first."""
    return {**info, "points": info["opponent_points"], "opponent_points": info["points"]}


class LeagueCourt:
    """One slot of a league's batch of games: the two-player ``arena`` and a :class:`CPUCourt` beside it,
    the game of each reset on the court its options name (``{COURT: CPU_COURT}``; by default the arena),
    the other options (an opening) that court's. Its turn order is the arena's."""

    def __init__(self, arena: PongArena, cpu: CPUCourt) -> None:
        self.courts = {ARENA_COURT: arena, CPU_COURT: cpu}
        self.staggered, self.turn_order = arena.staggered, arena.turn_order
        self.court: Any = arena

    def _begin(self, options: dict[str, Any] | None) -> dict[str, Any]:
        """The court ``options`` name is the one played from now on; the options left are its own."""
        options = dict(options or {})
        self.court = self.courts[options.pop(COURT, ARENA_COURT)]
        return options

    def start(self, seed: int | None = None, options: dict[str, Any] | None = None):
        own = self._begin(options)
        return self.court.start(seed=seed, options=own)

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        own = self._begin(options)
        return self.court.reset(seed=seed, options=own)

    def first_turn(self, action: int) -> Any:
        return self.court.first_turn(action)

    def second_turn(self, action: int):
        return self.court.second_turn(action)

    def step(self, actions: dict[Side, int]):
        return self.court.step(actions)

    def render(self) -> np.ndarray | None:
        return self.court.render()

    @property
    def fingerprint(self) -> str:
        return self.court.fingerprint

    def close(self) -> None:
        for court in self.courts.values():
            court.close()


def reads_pixels(agents: Iterable[Agent]) -> bool:
    """Whether any of these players reads its observations' pixels (:attr:`~agents.base.Agent.reads_pixels`):
    the ``pixels`` of the env they play in."""
    return any(agent.reads_pixels for agent in agents)


def make_pong_env(rules: GameRules, against_cpu: bool, render: bool = False, pixels: bool = True) -> Any:
    """The env of a Pong game played by ``rules``: Pong against the Atari CPU (which plays the left paddle)
    when ``against_cpu``, else the two-player arena with the rules' timing. Its observations are the dicts
    the players read (``obs_type="dict"``). The rules' sticky probability is ALE's repeat-action probability
    and their step cap the env's; their openings are the game loop's to play
    (:mod:`tournaments.play.openings`). ``pixels``: whether observations hold the frames, :func:`reads_pixels`
    of the players that will play in it (without them the env never grabs the RGB frame unless it renders,
    and its step costs a fraction)."""
    kwargs: dict[str, Any] = dict(
        obs_type="dict",
        points_to_win=rules.points_to_win,
        render_mode="rgb_array" if render else None,
        repeat_action_probability=rules.sticky,
        pixels=pixels,
    )
    if against_cpu:
        return SinglePlayer(PongVsCPU(**kwargs, max_steps=rules.max_steps))
    return PongArena(**kwargs, max_cycles=rules.max_steps, timing=rules.timing)


def make_league_court(rules: GameRules, pixels: bool = True) -> LeagueCourt:
    """The env of one slot of a league's batch whose pool holds the Atari CPU and other players: the arena
    and the CPU's game, both as :func:`make_pong_env` makes them by ``rules``."""
    arena = make_pong_env(rules, against_cpu=False, pixels=pixels)
    against_cpu = make_pong_env(rules, against_cpu=True, pixels=pixels).env
    return LeagueCourt(arena, CPUCourt(against_cpu, arena.staggered))


def make_pendulum_env(
    max_steps: int = PENDULUM_MAX_STEPS, actuator: str = "speed", dynamics: str = "inverted"
) -> SinglePlayer:
    """The pendulum with ``actuator`` (the speed servo, or ``"authors"``: the authors' ±125 N force) and
    ``dynamics`` (the inverted ones, or ``"authors"``: the authors' equations), for its one player
    (``"right"``)."""
    return SinglePlayer(CartPendulum(max_steps=max_steps, actuator=actuator, dynamics=dynamics))
