"""Pong against the Atari's built-in CPU as a Gymnasium env (``arena/PongVsCPU-v0``)."""

from __future__ import annotations

from typing import Any, ClassVar

import ale_py
import gymnasium as gym
import numpy as np
from gymnasium import spaces

from arena.worlds.pong.actions import ACTION_MEANINGS, ACTION_NAMES, PLAIN_ACTIONS, STAY, emulator_action
from arena.worlds.pong.copies import PRIMING_FRAMES, EmulatorCopies
from arena.worlds.pong.observation import Observation, holds_frame, observation, observation_space
from arena.worlds.pong.opening import opening_frames
from arena.worlds.pong.perception import PongPerception
from arena.worlds.pong.scoreboard import DEFAULT_MAX_STEPS, Scoreboard
from arena.worlds.pong.screen import EmulatorScreen
from arena.worlds.pong.start_state import StartState


class PongVsCPU(EmulatorScreen, EmulatorCopies, gym.Env):
    """Pong against the Atari's built-in CPU: ``ALE/Pong-v5`` with frameskip 4 and no sticky actions,
    i.e. the old PongDeterministic-v4. The player is the right (green) paddle; its interface is
    exactly that of one side of :class:`~arena.worlds.pong.two_player.PongArena`. Deep copies and pickles
    are independent envs at the same state (:mod:`arena.worlds.pong.copies`).

    ## Action Space

    ``Discrete(3)``: stay, up, down, serving automatically (:mod:`arena.worlds.pong.actions`);
    :meth:`get_action_meanings` names them as the ALE does, ``NOOP`` first.

    ## Observation Space

    By ``obs_type`` (:mod:`arena.worlds.pong.observation`): ``"rgb"`` (the default) the frame,
    ``Box(0, 255, (210, 160, 3), uint8)``; ``"grayscale"`` ``Box(0, 255, (210, 160), uint8)``;
    ``"features"`` the perception's ``Box(7)``; ``"dict"`` both, ``{"pixels", "features"}``.

    ## Rewards

    +1 when the CPU misses, −1 when you miss (:mod:`arena.worlds.pong.scoreboard`).

    ## Episode End

    Terminated when a player reaches ``points_to_win``; truncated after ``max_steps`` steps (the
    registered id's ``spec.max_episode_steps``, whose ``TimeLimit`` truncates on the same step).

    ## Arguments

    | Parameter | Type | Default | Description |
    |---|---|---|---|
    | ``obs_type`` | str | ``"rgb"`` | ``"rgb"``, ``"grayscale"``, ``"features"`` or ``"dict"`` |
    | ``frame_skip`` | int | 4 | emulator frames an action is repeated for, rewards summed |
    | ``points_to_win`` | int | 21 | the points that end a game |
    | ``max_steps`` | int | 16 000 | the step cap |
    | ``render_mode`` | str or None | None | ``"rgb_array"``: the emulator's frame |
    | ``serve`` | bool | True | FIRE added while no ball is in play |
    | ``repeat_action_probability`` | float | 0.0 | sticky actions (Machado et al. 2018; 0 is PongDeterministic) |
    | ``pixels`` | bool | True | with ``obs_type="dict"``: whether it holds the frame (:class:`FeaturesOnly`) |

    ``info`` holds numbers only, as numpy scalars (what TorchRL's ``default_info_dict_reader`` reads):
    ``points``, ``opponent_points``, ``steps`` and ``truncated_by_step_cap``. The game's
    :attr:`fingerprint` is read from the env.
    """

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
        obs_type: str = "rgb",
    ) -> None:
        self.obs_type, self.pixels = obs_type, holds_frame(obs_type, pixels)
        self.serve = serve
        self.frame_skip = frame_skip
        self.repeat_action_probability = repeat_action_probability
        self._last_move = PLAIN_ACTIONS[STAY]  # what the emulator was last told (a copy primes with it)
        self._start_emulator()
        self.render_mode = render_mode
        self.observation_space = observation_space(obs_type, pixels)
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

    def _observation(self) -> Observation:
        frame = self._latest_frame() if self.pixels else None
        return observation(self.obs_type, self.perception.features_array("right"), frame, "right")

    @property
    def fingerprint(self) -> str:
        """The game's fingerprint so far (:meth:`~arena.worlds.pong.scoreboard.Scoreboard.record`)."""
        return self.scoreboard.fingerprint

    def get_action_meanings(self) -> list[str]:
        """The ALE's names of the actions (:data:`~arena.worlds.pong.actions.ACTION_MEANINGS`), which Atari
        wrappers read: ``AtariPreprocessing`` and SB3's ``AtariWrapper`` need ``NOOP`` first."""
        return list(ACTION_MEANINGS)

    def render(self) -> np.ndarray | None:
        return self._latest_frame().copy() if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        self._ale_env.close()
