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
from arena.worlds.pong.actions import ACTION_NAMES, PLAIN_ACTIONS, STAY, emulator_action
from arena.worlds.pong.copies import PRIMING_FRAMES, EmulatorCopies
from arena.worlds.pong.observation import FRAME_SHAPE, FeaturesOnly, LazyPixels, observation_space
from arena.worlds.pong.opening import opening_frames
from arena.worlds.pong.perception import PongPerception
from arena.worlds.pong.scoreboard import DEFAULT_MAX_STEPS, Scoreboard
from arena.worlds.pong.screen import EmulatorScreen
from arena.worlds.pong.start_state import StartState

ROMS_DIR = os.path.join(os.path.dirname(ale_py.__file__), "roms")
NOOPS = (PLAIN_ACTIONS[STAY], PLAIN_ACTIONS[STAY])  # both paddles still, in Pong's minimal action set


class PongArena(EmulatorScreen, EmulatorCopies, ParallelEnv):
    """Two-player Pong on ``pettingzoo.atari.pong_v3``; agents ``"right"`` (green) and ``"left"`` (orange).

    Deep copies and pickles are independent arenas at the same state (:mod:`arena.worlds.pong.copies`).
    The perception reads the emulator's palette-index screen; the RGB frame is grabbed every step only
    when pixels may be read (``pixels``, or ``render_mode="rgb_array"``), and on demand by :meth:`state`."""

    _EMULATOR = ("_pong", "ale")

    metadata: ClassVar[dict[str, Any]] = {"name": "arena_pong_v0", "render_modes": ["rgb_array"], "render_fps": 15}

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
        """``repeat_action_probability``: sticky actions (Machado et al. 2018), from the next seeded reset.
        ``pixels``: whether observations hold the egocentric frames; without them they hold the features
        only (:class:`~arena.worlds.pong.observation.FeaturesOnly`), and the arena never grabs the RGB frame,
        which costs more than the rest of its step. The features are the same either way."""
        if frame_skip < 1:
            raise ValueError("frame_skip must be positive")
        self.frame_skip, self.render_mode = frame_skip, render_mode
        self.pixels = pixels
        self.serve = serve
        self.possible_agents: list[Side] = list(SIDES)
        self.agents: list[Side] = []
        self.repeat_action_probability = repeat_action_probability
        self._rom_sticky = 0.0  # the sticky actions the loaded ROM was started with (see _start_emulator)
        self._start_emulator()
        minimal = range(len(self._pong.action_mapping))  # every pair of moves, mapped once, not every step
        self._ale_actions = {(a, b): self._pong.action_mapping[[a, b]] for a in minimal for b in minimal}
        self._last_moves = self._ale_actions[NOOPS]  # what the emulator was last told (a copy primes with it)
        self._space = observation_space(pixels)
        self._actions = spaces.Discrete(len(ACTION_NAMES))
        self.perception = PongPerception()
        self.scoreboard = Scoreboard(points_to_win, max_steps)
        self._start_state = StartState()
        self._start_screen()
        self.state_space = spaces.Box(0, 255, FRAME_SHAPE, dtype=np.uint8)

    def _start_emulator(self, saved: Any | None = None) -> None:
        """pong_v3's two-player emulator core (ROM, two-player mode, action set); at ``saved`` if given
        (:class:`~arena.worlds.pong.copies.EmulatorCopies`).

        step() acts on its ALE directly and grabs one screen per agent step, not one per emulator frame;
        pong_v3's public parallel_env adds AEC round-trip wrappers that cost more than the whole perception
        (benchmarks/throughput.py). The ALE reads ``repeat_action_probability`` when a seed loads the ROM,
        so the arena's sticky actions start with the next seeded reset, and a copy of an arena that had one
        loads the ROM with them before it restores the state."""
        self._pong = pong_v3.raw_env(auto_rom_install_path=ROMS_DIR, max_cycles=2**62).unwrapped
        self.ale = self._pong.ale
        if self._rom_sticky:
            self.ale.setFloat("repeat_action_probability", self._rom_sticky)
            self._pong.reset(seed=0)  # loads the ROM with them; the restored state replaces everything else
            if saved is not None:  # the moves a frame that sticks repeats (arena.worlds.pong.copies)
                for _ in range(PRIMING_FRAMES):
                    self.ale.act(self._last_moves)
        self.ale.setFloat("repeat_action_probability", self.repeat_action_probability)
        if saved is not None:
            self._pong.restore_full_state(saved)

    def _save_emulator(self) -> Any:
        return self._pong.clone_full_state()

    def observation_space(self, agent: Side) -> spaces.Space:
        return self._space

    def action_space(self, agent: Side) -> spaces.Space:
        return self._actions

    def reset(self, seed: int | None = None, options: dict | None = None):
        """A new game; ``options={"opening": ...}`` plays an opening first (:mod:`arena.worlds.pong.opening`)."""
        sticky = bool(self._rom_sticky or self.repeat_action_probability)
        self._start_state.reset(
            seed, sticky, lambda seed: self._pong.reset(seed=seed), self._save_emulator, self._pong.restore_full_state
        )
        if seed is not None:  # the ROM the game runs on has the sticky actions of the settings
            self._rom_sticky = self.repeat_action_probability
        self.perception.reset(seed)
        self.scoreboard.reset()
        self.agents = list(SIDES)
        opening = opening_frames((options or {}).get("opening"), self.frame_skip)
        for moves in opening:  # both paddles, in pong_v3's player order
            self.ale.act(self._ale_actions[moves])
        self._last_moves = self._ale_actions[opening[-1] if opening else NOOPS]  # a reset leaves NOOPs
        self._look()
        return self._observations(), {side: self.scoreboard.info(side) for side in SIDES}

    def step(self, actions: dict[Side, int]):
        in_play = self.perception.ball_visible
        ale_actions = self._ale_actions[  # both paddles, in pong_v3's player order (right, left)
            emulator_action(actions.get("right", STAY), self.serve, in_play),
            emulator_action(actions.get("left", STAY), self.serve, in_play),
        ]
        self._last_moves = ale_actions
        right_reward = 0.0
        game_over = False
        for _ in range(self.frame_skip):  # what pong_v3's step does per frame, without its frame grab
            reward = self.ale.act(ale_actions).item(0)  # the right player's, as a plain int
            if reward:  # Pong ends on the frame whose point makes 21: no other frame can end the game
                right_reward += reward
                if self.ale.game_over():
                    game_over = True
                    break
        self._look()
        right_reward = self.scoreboard.record(right_reward, self.ale.getRAM)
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
        """The right player's pixels are the frame itself; the left player's mirrored frame is only built if
        read (:class:`LazyPixels`), from this step's frame: a new array every step, made read-only here so
        that nothing (the right player included) can change what the mirror will be built from. Without
        ``pixels``, the features alone."""
        if not self.pixels:
            return {side: FeaturesOnly(features=self.perception.features_array(side)) for side in SIDES}
        frame = self._latest_frame()
        frame.setflags(write=False)
        return {
            "right": {"pixels": frame, "features": self.perception.features_array("right")},
            "left": LazyPixels(self.perception.features_array("left"), frame, "left"),
        }

    def state(self) -> np.ndarray:
        """PettingZoo's global state (:attr:`state_space`): the latest frame as the emulator drew it, not
        mirrored for either player (a copy)."""
        return self._latest_frame().copy()

    def render(self) -> np.ndarray | None:
        return self._latest_frame().copy() if self.render_mode == "rgb_array" else None

    def clone_state(self) -> Any:
        """The emulator's state (ball, paddles, score), for :meth:`restore_state` in this or another arena."""
        return self._pong.clone_state()

    def restore_state(self, state: Any) -> None:
        """The emulator at ``state``; the observations and :meth:`state` stay those of the last step until
        the next."""
        self._latest_frame()
        self._pong.restore_state(state)

    def close(self) -> None:
        self._pong.close()
