"""Atari Pong for two players on PettingZoo's two-player ALE (``pettingzoo.atari.pong_v3``).

Every player gets the right-hand (green) paddle's interface: the actions of :mod:`arena.worlds.pong.actions`,
the observations of :mod:`arena.worlds.pong.observation` and the points of :mod:`arena.worlds.pong.scoreboard`.
"""

from __future__ import annotations

import os
from typing import Any, ClassVar

import ale_py
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from pettingzoo.atari import pong_v3

from arena.core.sides import SIDES, Side
from arena.worlds.pong.actions import ACTION_NAMES, STAY, emulator_action
from arena.worlds.pong.observation import FRAME_SHAPE, egocentric_frame, observation_space
from arena.worlds.pong.perception import PongPerception
from arena.worlds.pong.scoreboard import DEFAULT_MAX_STEPS, Scoreboard

ROMS_DIR = os.path.join(os.path.dirname(ale_py.__file__), "roms")


class PongArena(ParallelEnv):
    """Two-player Pong on ``pettingzoo.atari.pong_v3``; agents ``"right"`` (green) and ``"left"`` (orange)."""

    metadata: ClassVar[dict[str, Any]] = {"name": "arena_pong_v0", "render_modes": ["rgb_array"], "render_fps": 15}

    def __init__(
        self,
        frame_skip: int = 4,
        points_to_win: int = 21,
        max_steps: int = DEFAULT_MAX_STEPS,
        render_mode: str | None = None,
        serve: bool = True,
    ) -> None:
        if frame_skip < 1:
            raise ValueError("frame_skip must be positive")
        self.frame_skip, self.render_mode = frame_skip, render_mode
        self.serve = serve
        self.possible_agents: list[Side] = list(SIDES)
        self.agents: list[Side] = []
        # pong_v3's two-player emulator core (ROM, two-player mode, action set). step() acts on its ALE
        # directly and grabs one frame per agent step, not one per emulator frame; pong_v3's public
        # parallel_env adds AEC round-trip wrappers that cost more than the whole perception
        # (benchmarks/throughput.py).
        self._pong = pong_v3.raw_env(auto_rom_install_path=ROMS_DIR, max_cycles=2**62).unwrapped
        self.ale = self._pong.ale
        self._space = observation_space()
        self._actions = spaces.Discrete(len(ACTION_NAMES))
        self.perception = PongPerception()
        self.scoreboard = Scoreboard(points_to_win, max_steps)
        self._frame = np.zeros(FRAME_SHAPE, np.uint8)

    def observation_space(self, agent: Side) -> spaces.Space:
        return self._space

    def action_space(self, agent: Side) -> spaces.Space:
        return self._actions

    def reset(self, seed: int | None = None, options: dict | None = None):
        frames, _ = self._pong.reset(seed=seed)
        self.perception.reset(seed)
        self.scoreboard.reset()
        self.agents = list(SIDES)
        self._frame = frames["first_0"]
        self.perception.update(self._frame)
        return self._observations(), {side: self.scoreboard.info(side) for side in SIDES}

    def step(self, actions: dict[Side, int]):
        in_play = self.perception.ball_visible
        moves = [emulator_action(actions.get(side, STAY), self.serve, in_play) for side in SIDES]
        ale_actions = self._pong.action_mapping[moves]  # both paddles, in pong_v3's player order
        right_reward = 0.0
        game_over = False
        for _ in range(self.frame_skip):  # what pong_v3's step does per frame, without its frame grab
            right_reward += float(self.ale.act(ale_actions)[0])
            if self.ale.game_over():
                game_over = True
                break
        self._frame = self.ale.getScreenRGB()  # the one frame the players see
        self.perception.update(self._frame)
        right_reward = self.scoreboard.record(right_reward)
        terminated = game_over or self.scoreboard.decided
        truncated = self.scoreboard.capped
        rewards_out = {"right": right_reward, "left": -right_reward}
        observations = self._observations()
        infos = {side: self.scoreboard.info(side) for side in SIDES}
        terms = dict.fromkeys(SIDES, terminated)
        truncs = dict.fromkeys(SIDES, truncated)
        if terminated or truncated:
            self.agents = []
        return observations, rewards_out, terms, truncs, infos

    def _observations(self) -> dict[Side, dict[str, np.ndarray]]:
        return {
            side: {
                "pixels": egocentric_frame(self._frame, side),
                "features": self.perception.features_array(side),
            }
            for side in SIDES
        }

    def render(self) -> np.ndarray | None:
        return self._frame.copy() if self.render_mode == "rgb_array" else None

    def clone_state(self) -> Any:
        """The emulator's state (ball, paddles, score), for :meth:`restore_state` in this or another arena."""
        return self._pong.clone_state()

    def restore_state(self, state: Any) -> None:
        self._pong.restore_state(state)

    def close(self) -> None:
        self._pong.close()
