"""Atari Pong for two learning players (PettingZoo) and against the built-in CPU (Gymnasium).

Both envs give every player the same interface, that of the right-hand (green) paddle:

* **actions** ``Discrete(3)``: 0 = stay, 1 = up, 2 = down, sent to the emulator as NOOP, RIGHT and
  LEFT (Pong's minimal action set, the same in pong_v3 and ALE/Pong-v5, where RIGHT moves either
  paddle up and LEFT down). While no ball is in play they are sent as FIRE, RIGHTFIRE and LEFTFIRE
  instead, so every player serves automatically and nobody has to learn FIRE (an unserved ball costs a
  point after ~2 s). FIRE is never pressed during a rally: pressed at a paddle hit it changes the
  ball's flight, so rallies keep the plain actions' physics (``serve=False`` turns serving off;
  tests/test_pong.py replays a rally both ways and compares frames and RAM);
* **observations** ``Dict(pixels=Box(210, 160, 3), features=Box(7))``: the frame as the right-hand
  player sees it (the left player's is mirrored with the paddle colours swapped) and the paper's
  perception features (:mod:`arena.perception`) in the same egocentric frame;
* each action is repeated for ``frame_skip`` frames (4, as PongDeterministic-v4) and the rewards
  summed: +1 when the opponent misses, -1 when you miss (one point per step at most: see
  ``_Scoreboard.record``);
* a game ends when a player reaches ``points_to_win`` (21) and is truncated after ``max_steps``
  agent steps so endless rallies end; ``info["truncated_by_step_cap"]`` says which happened.
"""

from __future__ import annotations

import os
from typing import Any, ClassVar

import ale_py
import cv2
import gymnasium as gym
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv
from pettingzoo.atari import pong_v3

from arena.perception import CROP_TOP, FEATURES_HIGH, FEATURES_LOW, SIDES, PongPerception, Side

ACTION_NAMES = ("stay", "up", "down")
STAY, UP, DOWN = 0, 1, 2
# Indices into Pong's minimal action set [NOOP, FIRE, RIGHT, LEFT, RIGHTFIRE, LEFTFIRE].
SERVING_ACTIONS = np.array([1, 4, 5])
PLAIN_ACTIONS = np.array([0, 2, 3])
ROMS_DIR = os.path.join(os.path.dirname(ale_py.__file__), "roms")
FRAME_SHAPE = (210, 160, 3)
DEFAULT_MAX_STEPS = 20_000
PADDLE_RGB: dict[Side, np.ndarray] = {
    "right": np.array([92, 186, 92], np.uint8),
    "left": np.array([213, 130, 74], np.uint8),
}
# Where the egocentric mirror must swap colours: the score line and the two paddle column bands.
_COLOUR_REGIONS = (np.s_[:CROP_TOP], np.s_[CROP_TOP:, 16:20], np.s_[CROP_TOP:, 140:144])


def emulator_action(action: int, serve: bool, ball_in_play: bool) -> int:
    """The index in Pong's minimal action set for stay/up/down: the FIRE variants while a ball is to be
    served (and ``serve`` is on), the plain moves otherwise."""
    table = SERVING_ACTIONS if serve and not ball_in_play else PLAIN_ACTIONS
    return int(table[action])


def observation_space() -> spaces.Dict:
    """The observation space shared by every player of every Pong env here."""
    return spaces.Dict(
        {
            "pixels": spaces.Box(0, 255, FRAME_SHAPE, dtype=np.uint8),
            "features": spaces.Box(FEATURES_LOW, FEATURES_HIGH, dtype=np.float32),
        }
    )


def _swap_lut() -> np.ndarray:
    """A per-channel lookup table exchanging the two paddle colours (no other colour of the score line or
    of the paddle bands shares their channel values)."""
    lut = np.repeat(np.arange(256, dtype=np.uint8)[:, None], 3, axis=1)
    for channel, (green, orange) in enumerate(zip(PADDLE_RGB["right"], PADDLE_RGB["left"], strict=True)):
        lut[green, channel], lut[orange, channel] = orange, green
    return lut.reshape(256, 1, 3)


_SWAP_LUT = _swap_lut()


def egocentric_frame(frame: np.ndarray, side: Side) -> np.ndarray:
    """The frame as ``side`` sees it: unchanged for the right player; for the left one mirrored, with the
    paddle (and score) colours swapped, so that the own paddle is always the green one on the right.

    Paddles never leave their column bands and the score stays above the court, so colours are only
    swapped there (tests/test_pong.py checks this equals a whole-frame swap on real frames)."""
    if side == "right":
        return frame
    mirrored = cv2.flip(frame, 1)
    for region in _COLOUR_REGIONS:
        mirrored[region] = cv2.LUT(np.ascontiguousarray(mirrored[region]), _SWAP_LUT)
    return mirrored


class _Scoreboard:
    """Points, the points-to-win rule and the step cap, shared by both envs."""

    def __init__(self, points_to_win: int, max_steps: int) -> None:
        if points_to_win < 1 or max_steps < 1:
            raise ValueError("points_to_win and max_steps must be positive")
        self.points_to_win, self.max_steps = points_to_win, max_steps
        self.reset()

    def reset(self) -> None:
        self.points: dict[Side, int] = {"right": 0, "left": 0}
        self.steps = 0

    def record(self, emulator_reward: float) -> float:
        """Count one step; returns the right player's reward: +1, −1 or 0.

        A step of 4 frames holds at most one point, so only the sign of the emulator's reward counts. The
        emulator's own reward is the change of the score difference, and after very long rallies the ROM
        has been seen to reset the CPU's score (a +9 "reward" at step 16 303 of a game vs the CPU,
        tests/test_pong.py), which would otherwise count as nine points."""
        self.steps += 1
        reward = float(np.sign(emulator_reward))
        if reward > 0:
            self.points["right"] += 1
        elif reward < 0:
            self.points["left"] += 1
        return reward

    @property
    def decided(self) -> bool:
        return max(self.points.values()) >= self.points_to_win

    @property
    def capped(self) -> bool:
        return not self.decided and self.steps >= self.max_steps

    def info(self, side: Side) -> dict[str, Any]:
        other: Side = "left" if side == "right" else "right"
        return {
            "points": self.points[side],
            "opponent_points": self.points[other],
            "steps": self.steps,
            "truncated_by_step_cap": self.capped,
        }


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
        self.scoreboard = _Scoreboard(points_to_win, max_steps)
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


class PongVsCPU(gym.Env):
    """Pong against the Atari's built-in CPU: ``ALE/Pong-v5`` with frameskip 4 and no sticky actions,
    i.e. the old PongDeterministic-v4. The player is the right (green) paddle; its interface is
    exactly that of one side of :class:`PongArena`."""

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 15}

    def __init__(
        self,
        frame_skip: int = 4,
        points_to_win: int = 21,
        max_steps: int = DEFAULT_MAX_STEPS,
        render_mode: str | None = None,
        serve: bool = True,
    ) -> None:
        gym.register_envs(ale_py)
        self.serve = serve
        self._ale_env = gym.make(
            "ALE/Pong-v5", frameskip=frame_skip, repeat_action_probability=0.0, render_mode=None
        ).unwrapped
        self.ale = self._ale_env.ale
        self.render_mode = render_mode
        self.observation_space = observation_space()
        self.action_space = spaces.Discrete(len(ACTION_NAMES))
        self.perception = PongPerception()
        self.scoreboard = _Scoreboard(points_to_win, max_steps)
        self._frame = np.zeros(FRAME_SHAPE, np.uint8)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self._frame, _ = self._ale_env.reset(seed=seed)
        self.perception.reset(seed)
        self.scoreboard.reset()
        self.perception.update(self._frame)
        return self._observation(), self.scoreboard.info("right")

    def step(self, action: int):
        self._frame, reward, game_over, _, _ = self._ale_env.step(
            emulator_action(int(action), self.serve, self.perception.ball_visible)
        )
        self.perception.update(self._frame)
        reward = self.scoreboard.record(float(reward))
        terminated = bool(game_over) or self.scoreboard.decided
        return (
            self._observation(),
            float(reward),
            terminated,
            self.scoreboard.capped,
            self.scoreboard.info("right"),
        )

    def _observation(self) -> dict[str, np.ndarray]:
        return {"pixels": self._frame, "features": self.perception.features_array("right")}

    def render(self) -> np.ndarray | None:
        return self._frame.copy() if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        self._ale_env.close()
