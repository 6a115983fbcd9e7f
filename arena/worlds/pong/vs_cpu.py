"""Pong against the Atari's built-in CPU as a Gymnasium env (``arena/PongVsCPU-v0``)."""

from __future__ import annotations

import copy
from typing import Any, ClassVar

import ale_py
import gymnasium as gym
import numpy as np
from gymnasium import spaces

from arena.worlds import env_input
from arena.worlds.pong.actions import ACTION_NAMES, PLAIN_ACTIONS, STAY, PongControls, emulator_action
from arena.worlds.pong.copies import PRIMING_FRAMES, EmulatorCopies
from arena.worlds.pong.observation import Observation, holds_frame, observation, observation_space
from arena.worlds.pong.opening import opening_frames
from arena.worlds.pong.perception import PongPerception
from arena.worlds.pong.scoreboard import DEFAULT_MAX_STEPS, Scoreboard
from arena.worlds.pong.screen import EmulatorScreen
from arena.worlds.pong.start_state import StartState


class PongVsCPU(PongControls, EmulatorScreen, EmulatorCopies, gym.Env):
    """Pong against the Atari's built-in CPU: ``ALE/Pong-v5`` with frameskip 4 and no sticky actions,
    i.e. the old PongDeterministic-v4. The player is the right (green) paddle; its interface is
    exactly that of one side of :class:`~arena.worlds.pong.two_player.PongArena`. Deep copies and pickles
    are independent envs at the same state (:mod:`arena.worlds.pong.copies`).

    ## Action Space

    ``Discrete(3)``: stay, up, down, serving automatically (:mod:`arena.worlds.pong.actions`);
    :meth:`get_action_meanings` names them as the ALE does, ``NOOP`` first, and :meth:`get_keys_to_action`
    gives their keys (``gymnasium.utils.play``). Anything else is a ``ValueError``.

    ## Observation Space

    By ``obs_type`` (:mod:`arena.worlds.pong.observation`): ``"rgb"`` (the default) the frame,
    ``Box(0, 255, (210, 160, 3), uint8)``; ``"grayscale"`` ``Box(0, 255, (210, 160), uint8)``;
    ``"features"`` the perception's ``Box(7)``; ``"dict"`` both, ``{"pixels", "features"}``.

    ## Rewards

    +1 when the CPU misses, −1 when you miss (:mod:`arena.worlds.pong.scoreboard`).

    ## Episode End

    Terminated when a player reaches ``points_to_win``; truncated after ``max_steps`` steps (the
    registered id's ``spec.max_episode_steps``, whose ``TimeLimit`` truncates on the same step). A step
    after the game ended, before the first reset or after :meth:`close` is a ``RuntimeError``.

    ## Arguments

    | Parameter | Type | Default | Description |
    |---|---|---|---|
    | ``obs_type`` | str | ``"rgb"`` | ``"rgb"``, ``"grayscale"``, ``"features"`` or ``"dict"`` |
    | ``frame_skip`` | int | 4 | frames an action is repeated for, rewards summed (1: one frame a step, as ALE's) |
    | ``points_to_win`` | int | 21 | the points that end a game |
    | ``max_steps`` | int | 16 000 | the step cap |
    | ``render_mode`` | str or None | None | ``"rgb_array"``: the emulator's frame |
    | ``serve`` | bool | True | FIRE added while no ball is in play |
    | ``repeat_action_probability`` | float | 0.0 | sticky actions (Machado et al. 2018; 0 is PongDeterministic) |
    | ``pixels`` | bool | True | with ``obs_type="dict"``: whether it holds the frame (:class:`FeaturesOnly`) |

    Each value is checked as Gymnasium's envs check theirs (:mod:`arena.worlds.env_input`); so are
    :meth:`reset`'s options, a dict or None whose ``"opening"`` is checked and bounded
    (:func:`~arena.worlds.pong.opening.checked_opening`).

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
        self.frame_skip = env_input.whole_number(frame_skip, "frame_skip", 1)
        self.render_mode = env_input.render_mode(render_mode, self.metadata["render_modes"])
        self.repeat_action_probability = env_input.probability(repeat_action_probability, "repeat_action_probability")
        self.obs_type, self.pixels = obs_type, holds_frame(obs_type, pixels)
        self.serve = serve
        self._playing = self._closed = False  # a game in progress; close() called
        self._last_move = PLAIN_ACTIONS[STAY]  # what the emulator was last told (a copy primes with it)
        self._start_emulator()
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

    @property
    def _frameskip(self) -> int:
        """:attr:`frame_skip` by the name of ALE's ``AtariEnv``, which Gymnasium's ``AtariPreprocessing``
        reads: it skips frames itself only over an env of ``frame_skip=1``."""
        return self.frame_skip

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """A new game; ``options={"opening": ...}`` plays an opening first (:mod:`arena.worlds.pong.opening`)."""
        if self._closed:
            raise RuntimeError("the env is closed")
        opening = opening_frames(env_input.reset_options(options).get("opening"), self.frame_skip)
        super().reset(seed=seed)
        sticky = bool(self.repeat_action_probability)
        self._start_state.reset(
            seed, sticky, lambda seed: self._ale_env.reset(seed=seed), self._save_emulator, self._ale_env.restore_state
        )
        for right, _cpu in opening:  # the CPU plays its own paddle
            self.ale.act(self._ale_env._action_set[right])
        self._last_move = opening[-1][0] if opening else PLAIN_ACTIONS[STAY]  # a reset leaves a NOOP
        self.perception.reset(seed)
        self.scoreboard.reset(self.ale.getRAM())
        self._look()
        self._playing = True
        return self._observation(), self.scoreboard.info("right")

    def step(self, action: int):
        if not self._playing:
            raise RuntimeError("the env is closed" if self._closed else "the game is over or not begun: reset first")
        self._last_move = emulator_action(action, self.serve, self.perception.ball_visible)
        move, reward = self._ale_env._action_set[self._last_move], 0.0
        for _ in range(self.frame_skip):  # what the ALE env's step does, without its frame grab
            reward += self.ale.act(move, 1.0)
        game_over = self.ale.game_over(with_truncation=False)
        self._look()
        reward = self.scoreboard.record(reward, self.ale.getRAM)
        terminated, truncated = game_over or self.scoreboard.decided, self.scoreboard.capped
        self._playing = not (terminated or truncated)
        return self._observation(), float(reward), terminated, truncated, self.scoreboard.info("right")

    def _observation(self) -> Observation:
        frame = self._latest_frame() if self.pixels else None
        return observation(self.obs_type, self.perception.features_array("right"), frame, "right")

    @property
    def fingerprint(self) -> str:
        """The game's fingerprint so far (:meth:`~arena.worlds.pong.scoreboard.Scoreboard.record`)."""
        return self.scoreboard.fingerprint

    def clone_state(self, include_rng: bool = False) -> tuple[ale_py.ALEState, int, tuple, PongPerception]:
        """The game's state, for :meth:`restore_state` in this or another env, as ALE's ``AtariEnv`` clones
        its own (``include_rng``: with the generator of sticky actions): the emulator's (ball, paddles, the
        CPU, score), the move it was last told, the score and what the player perceived (as the arena's)."""
        emulator = self._ale_env.clone_state(include_rng=include_rng)
        return emulator, self._last_move, self.scoreboard.saved(), copy.deepcopy(self.perception)

    def restore_state(self, state: tuple[ale_py.ALEState, int, tuple, PongPerception]) -> None:
        """The game at ``state``, played on from there; the observation and :meth:`render` stay those of the
        last step until the next."""
        if self._closed:
            raise RuntimeError("the env is closed")
        self._latest_frame()
        emulator, self._last_move, scoreboard, perception = state
        self.perception = copy.deepcopy(perception)
        self._ale_env.restore_state(emulator)
        self.scoreboard.restore(scoreboard)
        self._playing = not (self.ale.game_over(with_truncation=False) or self.scoreboard.decided
                             or self.scoreboard.capped)  # fmt: skip

    def render(self) -> np.ndarray | None:
        return self._latest_frame().copy() if self.render_mode == "rgb_array" else None

    def close(self) -> None:
        """The emulator's env closed; the env plays no more."""
        self._playing, self._closed = False, True
        self._ale_env.close()
