"""Pong against the Atari's built-in CPU as a Gymnasium env (``arena/PongVsCPU-v0``)."""

from __future__ import annotations

from typing import Any, ClassVar

import ale_py
import gymnasium as gym
import numpy as np
from gymnasium import spaces

from arena.worlds.pong.actions import ACTION_NAMES, PLAIN_ACTIONS, STAY, emulator_action
from arena.worlds.pong.copies import PRIMING_FRAMES, EmulatorCopies
from arena.worlds.pong.observation import FeaturesOnly, observation_space
from arena.worlds.pong.opening import opening_frames
from arena.worlds.pong.perception import PongPerception
from arena.worlds.pong.scoreboard import DEFAULT_MAX_STEPS, Scoreboard
from arena.worlds.pong.screen import EmulatorScreen
from arena.worlds.pong.start_state import StartState


class PongVsCPU(EmulatorScreen, EmulatorCopies, gym.Env):
    """Pong against the Atari's built-in CPU: ``ALE/Pong-v5`` with frameskip 4 and no sticky actions,
    i.e. the old PongDeterministic-v4. The player is the right (green) paddle; its interface is
    exactly that of one side of :class:`PongArena`, ``pixels`` included. Deep copies and pickles are
    independent envs at the same state (:mod:`arena.worlds.pong.copies`)."""

    _EMULATOR = ("_ale_env", "ale")

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 15}

    def __init__(
        self,
        frame_skip: int = 4,
        points_to_win: int = 21,
        max_steps: int = DEFAULT_MAX_STEPS,
        render_mode: str | None = None,
        serve: bool = True,
        repeat_action_probability: float = 0.0,
        pixels: bool = True,
    ) -> None:
        """``repeat_action_probability``: sticky actions (Machado et al. 2018; 0 is PongDeterministic).
        ``pixels``: whether observations hold the frame (:class:`~arena.worlds.pong.two_player.PongArena`)."""
        self.serve, self.pixels = serve, pixels
        self.frame_skip = frame_skip
        self.repeat_action_probability = repeat_action_probability
        self._last_move = PLAIN_ACTIONS[STAY]  # what the emulator was last told (a copy primes with it)
        self._start_emulator()
        self.render_mode = render_mode
        self.observation_space = observation_space(pixels)
        self.action_space = spaces.Discrete(len(ACTION_NAMES))
        self.perception = PongPerception()
        self.scoreboard = Scoreboard(points_to_win, max_steps)
        self._start_state = StartState()
        self._start_screen()

    def _start_emulator(self, saved: ale_py.ALEState | None = None) -> None:
        """``ALE/Pong-v5`` with this env's frame skip and sticky actions; at ``saved`` if given
        (:class:`~arena.worlds.pong.copies.EmulatorCopies`)."""
        gym.register_envs(ale_py)
        self._ale_env = gym.make(
            "ALE/Pong-v5",
            frameskip=self.frame_skip,
            repeat_action_probability=self.repeat_action_probability,
            render_mode=None,
        ).unwrapped
        self.ale = self._ale_env.ale
        if saved is None:
            return
        if self.repeat_action_probability:  # the move a frame that sticks repeats (arena.worlds.pong.copies)
            for _ in range(PRIMING_FRAMES):
                self.ale.act(self._ale_env._action_set[self._last_move])
        self._ale_env.restore_state(saved)

    def _save_emulator(self) -> ale_py.ALEState:
        return self._ale_env.clone_state(include_rng=True)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """A new game; ``options={"opening": ...}`` plays an opening first (:mod:`arena.worlds.pong.opening`)."""
        super().reset(seed=seed)
        sticky = bool(self.repeat_action_probability)
        self._start_state.reset(
            seed, sticky, lambda seed: self._ale_env.reset(seed=seed), self._save_emulator, self._ale_env.restore_state
        )
        opening = opening_frames((options or {}).get("opening"), self.frame_skip)
        for right, _cpu in opening:  # the CPU plays its own paddle
            self.ale.act(self._ale_env._action_set[right])
        self._last_move = opening[-1][0] if opening else PLAIN_ACTIONS[STAY]  # a reset leaves a NOOP
        self.perception.reset(seed)
        self.scoreboard.reset()
        self._look()
        return self._observation(), self.scoreboard.info("right")

    def step(self, action: int):
        self._last_move = emulator_action(int(action), self.serve, self.perception.ball_visible)
        move, reward = self._ale_env._action_set[self._last_move], 0.0
        for _ in range(self.frame_skip):  # what the ALE env's step does, without its frame grab
            reward += self.ale.act(move, 1.0)
        game_over = self.ale.game_over(with_truncation=False)
        self._look()
        reward = self.scoreboard.record(reward, self.ale.getRAM)
        terminated = game_over or self.scoreboard.decided
        return (
            self._observation(),
            float(reward),
            terminated,
            self.scoreboard.capped,
            self.scoreboard.info("right"),
        )

    def _observation(self) -> dict[str, np.ndarray]:
        features = self.perception.features_array("right")
        if not self.pixels:
            return FeaturesOnly(features=features)
        return {"pixels": self._latest_frame(), "features": features}

    def render(self) -> np.ndarray | None:
        return self._latest_frame().copy() if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        self._ale_env.close()
