"""The env a game is played in, as the one game loop (:mod:`tournaments.play.game`) sees it: a parallel
env keyed by side. Pong between two players is the two-player arena itself; Pong against the Atari CPU
and the pendulum are single-player Gymnasium envs behind the same adapter, :class:`SinglePlayer`."""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any

import gymnasium as gym
import numpy as np

from agents.base import Agent
from agents.spec import parse_spec
from arena.core.sides import Side
from arena.worlds.pendulum.env import CartPendulum
from arena.worlds.pendulum.physics import DEFAULT_MAX_STEPS as PENDULUM_MAX_STEPS
from arena.worlds.pong.two_player import PongArena
from arena.worlds.pong.vs_cpu import PongVsCPU
from tournaments.play.rules import GameRules


class SinglePlayer:
    """A single-player Gymnasium env as a one-agent parallel env whose agent is ``"right"``."""

    def __init__(self, env: gym.Env) -> None:
        self.env = env

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None):
        observation, info = self.env.reset(seed=seed, options=options)
        return {"right": observation}, {"right": info}

    def step(self, actions: dict[Side, int]):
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


def is_cpu(spec: str) -> bool:
    """Whether a spec names the Atari's built-in opponent."""
    return parse_spec(spec).name == "cpu"


def reads_pixels(agents: Iterable[Agent]) -> bool:
    """Whether any of these players reads its observations' pixels (:attr:`~agents.base.Agent.reads_pixels`):
    the ``pixels`` of the env they play in."""
    return any(agent.reads_pixels for agent in agents)


def make_pong_env(right: str, left: str, rules: GameRules, render: bool = False, pixels: bool = True) -> Any:
    """The env for a Pong pairing played by ``rules``: Pong against the Atari CPU when the left side is
    ``cpu``, else the two-player arena with the rules' timing. The CPU only ever plays the left paddle. Its
    observations are the dicts the players read (``obs_type="dict"``). The rules' sticky probability is
    ALE's repeat-action probability and their step cap the env's; their openings are the game loop's to
    play (:mod:`tournaments.play.openings`). ``pixels``: whether observations hold the frames,
    :func:`reads_pixels` of the players that will play in it (without them the env never grabs the RGB frame
    unless it renders, and its step costs a fraction)."""
    if is_cpu(right):
        raise ValueError("the Atari CPU always plays the left paddle")
    kwargs: dict[str, Any] = dict(
        obs_type="dict",
        points_to_win=rules.points_to_win,
        render_mode="rgb_array" if render else None,
        repeat_action_probability=rules.sticky,
        pixels=pixels,
    )
    if is_cpu(left):
        return SinglePlayer(PongVsCPU(**kwargs, max_steps=rules.max_steps))
    return PongArena(**kwargs, max_cycles=rules.max_steps, timing=rules.timing)


def make_pendulum_env(
    max_steps: int = PENDULUM_MAX_STEPS, actuator: str = "speed", dynamics: str = "inverted"
) -> SinglePlayer:
    """The pendulum with ``actuator`` (the speed servo, or ``"authors"``: the authors' ±125 N force) and
    ``dynamics`` (the inverted ones, or ``"authors"``: the authors' equations), for its one player
    (``"right"``)."""
    return SinglePlayer(CartPendulum(max_steps=max_steps, actuator=actuator, dynamics=dynamics))
