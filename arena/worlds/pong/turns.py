"""Two-player Pong in PettingZoo's AEC API: the players act one after the other, as the fair timing has them
decide (:mod:`arena.worlds.pong.two_player`).

Agents
    ``"right"`` (green) then ``"left"`` (orange), every step. Under the fair timing the right player's
    action starts the step's first frame, and the left player then observes the court after it; under the
    simultaneous timing both observe the court after the last step and the step's frames run once both
    have acted.
Spaces, reward, episode end
    Those of :class:`~arena.worlds.pong.two_player.PongArena`, whose checks hold here too (an action that is
    not 0, 1 or 2 is a ``ValueError``; once the game ended, each player's only action is None, and a step
    after that is a ``RuntimeError``). A step's point is scored when the step ends, after the left player's
    action; each player reads its reward in ``last()`` before its next action.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import AECEnv

from arena.core.sides import SIDES, Side
from arena.worlds.env_input import discrete_action
from arena.worlds.pong.actions import ACTION_NAMES, PongControls
from arena.worlds.pong.two_player import PongArena


class PongArenaAEC(PongControls, AECEnv):
    """:class:`~arena.worlds.pong.two_player.PongArena` (built with these keyword arguments) in turns."""

    # Not "is_parallelizable": PettingZoo's aec_to_parallel would have the left player decide before the right
    # player's first frame; the arena's own parallel step (PongArena.step) is the parallel form of this game.
    metadata: ClassVar[dict[str, Any]] = {"name": "arena_pong_aec_v0", "render_modes": ["rgb_array"], "render_fps": 15}

    def __init__(self, **arena: Any) -> None:
        super().__init__()
        self.arena = PongArena(**arena)
        self.render_mode = self.arena.render_mode
        self.possible_agents: list[Side] = list(SIDES)
        self.agents: list[Side] = []
        self.state_space = self.arena.state_space
        self._observations: dict[Side, Any] = {}
        self._first_action = 0  # the right player's action, under the simultaneous timing, until the left acts

    def observation_space(self, agent: Side) -> spaces.Space:
        return self.arena.observation_space(agent)

    def action_space(self, agent: Side) -> spaces.Space:
        return self.arena.action_space(agent)

    def reset(self, seed: int | None = None, options: dict | None = None) -> None:
        if self.arena.staggered:
            observations, infos = self.arena.start(seed, options)
            observations["left"] = self.arena.observe("left")  # what it has seen before its first turn
        else:
            observations, infos = self.arena.reset(seed, options)
        self._observations = observations
        self.agents = list(SIDES)
        self.rewards = dict.fromkeys(SIDES, 0.0)
        self._cumulative_rewards = dict.fromkeys(SIDES, 0.0)
        self.terminations = dict.fromkeys(SIDES, False)
        self.truncations = dict.fromkeys(SIDES, False)
        self.infos = infos
        self.agent_selection = "right"

    def observe(self, agent: Side) -> Any:
        return self._observations[agent]

    def step(self, action: int | None) -> None:
        if not self.agents:
            raise RuntimeError("the game is over: reset the env for the next")
        agent = self.agent_selection
        if self.terminations[agent] or self.truncations[agent]:
            self._was_dead_step(action)
            return
        self._cumulative_rewards[agent] = 0.0
        if agent == "right":
            if self.arena.staggered:
                self._observations["left"] = self.arena.first_turn(action)
            else:
                self._first_action = discrete_action(action, len(ACTION_NAMES))
            self._clear_rewards()
            self.agent_selection = "left"
            return
        if self.arena.staggered:
            step = self.arena.second_turn(action)
        else:
            step = self.arena.step({"right": self._first_action, "left": action})
        self._observations, self.rewards, self.terminations, self.truncations, self.infos = step
        self.rewards = dict(self.rewards)
        self._accumulate_rewards()
        self.agent_selection = "right"

    @property
    def fingerprint(self) -> str:
        return self.arena.fingerprint

    def state(self) -> np.ndarray:
        return self.arena.state()

    def render(self) -> np.ndarray | None:
        return self.arena.render()

    def close(self) -> None:
        self.arena.close()
