"""Two-player Atari Pong on PettingZoo's two-player ALE (``pettingzoo.atari.pong_v3``): the arena.

| Import | ``from arena import pong_v0``: ``pong_v0.parallel_env()``, ``pong_v0.env()`` in turns |
|---|---|
| Actions | Discrete; Parallel API: yes (AEC: :mod:`arena.worlds.pong.turns`) |
| Manual Control | ``get_keys_to_action()``: ALE's ``w`` up, ``s`` down (:mod:`arena.worlds.pong.actions`) |
| Agents | ``agents = ["right", "left"]``, the seats' names (green, orange) throughout the arena |
| Action Shape, Values | (), 0 stay, 1 up, 2 down, serving automatically (:mod:`arena.worlds.pong.actions`) |
| Observation Shape, Values | (210, 160, 3), [0, 255] by default; egocentric (:mod:`arena.worlds.pong.observation`) |
| State Shape | (210, 160, 3): the frame, not mirrored (``state()``, ``state_space``) |

Rewards are +1 to the player whose opponent misses, −1 to the one who misses; a game is terminated at
``points_to_win`` and truncated at the step cap (:mod:`arena.worlds.pong.scoreboard`). ``info`` holds
numbers only (numpy scalars): ``points``, ``opponent_points`` (each player's own first), ``steps``,
``truncated_by_step_cap``; the game's ``fingerprint`` is read from the env.

## Arguments

| Parameter | Type | Default | Description |
|---|---|---|---|
| ``obs_type`` | str | ``"rgb"`` | ``"rgb"``, ``"grayscale"``, ``"features"`` (``Box(7)``) or ``"dict"``: both |
| ``timing`` | str | ``"fair"`` | ``"fair"``: the players decide in turn, or ``"simultaneous"`` (pong_v3's) |
| ``frame_skip`` | int | 4 | emulator frames a step lasts, rewards summed |
| ``points_to_win`` | int | 21 | the points that end a game |
| ``max_cycles`` | int | 16 000 | the step cap (PettingZoo's name) |
| ``render_mode`` | str or None | None | ``"rgb_array"``: the emulator's frame |
| ``serve`` | bool | True | FIRE added while no ball is in play |
| ``repeat_action_probability`` | float | 0.0 | sticky actions (Machado et al. 2018), from the next seeded reset |
| ``pixels`` | bool | True | with ``obs_type="dict"``: whether it holds the frame (the features are the same) |

Each is checked as Gymnasium's envs check theirs (:mod:`arena.worlds.env_input`), and so are both players'
actions and the reset's options (``{"opening": ...}``, :mod:`arena.worlds.pong.opening`); a step after the
game ended, before the first reset or after ``close()`` is a ``RuntimeError``.

Timing: the emulator reads the paddles on alternate frames, so under the fair timing the players decide in
turn (``start``, ``first_turn``, ``second_turn``: the game loop's order), and the parallel ``step`` shows the
left player the court one frame ahead (a *peek*): docs/seats.md has the schedule and what it measures.

## Version History

* v0: the first version (mprl-arena 0.1.0).
"""

from __future__ import annotations

import copy
from typing import Any, ClassVar, NoReturn

import numpy as np
from gymnasium import spaces
from gymnasium.utils import seeding
from pettingzoo import ParallelEnv

from arena.core.seeds import derive_seed
from arena.core.sides import SIDES, Side
from arena.worlds import env_input
from arena.worlds.pong.actions import ACTION_NAMES, PLAIN_ACTIONS, STAY, PongControls, emulator_action
from arena.worlds.pong.copies import PRIMING_FRAMES, EmulatorCopies
from arena.worlds.pong.emulator import TwoPlayerPong
from arena.worlds.pong.observation import FRAME_SHAPE, Observation, holds_frame, observation, observation_space
from arena.worlds.pong.opening import opening_frames
from arena.worlds.pong.perception import PongPerception
from arena.worlds.pong.scoreboard import DEFAULT_MAX_STEPS, Scoreboard
from arena.worlds.pong.screen import EmulatorScreen
from arena.worlds.pong.start_state import StartState

NOOPS = (PLAIN_ACTIONS[STAY], PLAIN_ACTIONS[STAY])  # both paddles still, in Pong's minimal action set
TIMINGS = ("fair", "simultaneous")  # the schedules of a step (docs/seats.md)
TURN_ORDER: tuple[Side, Side] = ("right", "left")  # who decides first and second in a step of the fair timing
Step = tuple[dict[Side, Observation], dict[Side, float], dict[Side, bool], dict[Side, bool], dict[Side, dict[str, Any]]]


class PongArena(PongControls, EmulatorScreen, EmulatorCopies, ParallelEnv):
    """The arena of the module's card; its RGB frame is grabbed only when pixels may be read, else on demand
    (:mod:`arena.worlds.pong.screen`), and its copies and pickles are independent arenas at the same state
    (:mod:`arena.worlds.pong.copies`)."""

    _EMULATOR = ("_pong", "ale")

    metadata: ClassVar[dict[str, Any]] = {"name": "arena_pong_v0", "render_modes": ["rgb_array"], "render_fps": 15}

    def __init__(
        self,
        frame_skip: int = 4,
        points_to_win: int = 21,
        max_cycles: int = DEFAULT_MAX_STEPS,
        render_mode: str | None = None,
        serve: bool = True,
        repeat_action_probability: float = 0.0,
        pixels: bool = True,
        timing: str = "fair",
        obs_type: str = "rgb",
    ) -> None:
        if timing not in TIMINGS:
            raise ValueError(f"timing must be one of {', '.join(TIMINGS)}, got {timing!r}")
        self.frame_skip = env_input.whole_number(frame_skip, "frame_skip", 1)
        self.render_mode = env_input.render_mode(render_mode, self.metadata["render_modes"])
        self.obs_type, self.pixels = obs_type, holds_frame(obs_type, pixels)
        self.serve, self.timing = serve, timing
        self.staggered = timing == "fair"  # the players decide in turn within a step (TURN_ORDER)
        self.turn_order = TURN_ORDER
        self.possible_agents: list[Side] = list(SIDES)
        self.agents: list[Side] = []
        self.repeat_action_probability = env_input.probability(repeat_action_probability, "repeat_action_probability")
        self._closed = False
        # Clients' generator (SuperSuit's frame_skip_v0 draws from it), seeded by each seeded reset as Gymnasium's
        # envs seed theirs; the game itself draws nothing from it.
        self.np_random: np.random.Generator = seeding.np_random()[0]
        self._rom_sticky = 0.0  # the sticky actions the loaded ROM was started with (see _start_emulator)
        self._moves = NOOPS  # the (right, left) moves the emulator was last told, in the minimal action set
        self._start_emulator()
        self._space = observation_space(obs_type, pixels)
        self._actions = spaces.Discrete(len(ACTION_NAMES))
        self.perception = PongPerception()  # what the right player sees (both players, simultaneously timed)
        self._left_perception = PongPerception() if self.staggered else self.perception
        self.scoreboard = Scoreboard(points_to_win, max_cycles)
        self._start_state = StartState()
        self._start_screen()
        self._left_screen = np.zeros(FRAME_SHAPE[:2], np.uint8)
        self._left_frame: np.ndarray | None = None  # the RGB frame the left player saw last (if held)
        self._step_reward, self._game_over = 0.0, False  # of the step in progress
        self.state_space = spaces.Box(0, 255, FRAME_SHAPE, dtype=np.uint8)

    def _start_emulator(self, saved: Any | None = None) -> None:
        """pong_v3's emulator core (:class:`~arena.worlds.pong.emulator.TwoPlayerPong`), at ``saved`` if given
        (:mod:`arena.worlds.pong.copies`). The ALE reads its sticky actions when a seed loads the ROM, so they
        start with the next seeded reset, and a copy of an arena that had one loads the ROM with them."""
        self._pong = TwoPlayerPong()
        self.ale = self._pong.ale
        if self._rom_sticky:
            self.ale.setFloat("repeat_action_probability", self._rom_sticky)
            self._pong.reset(seed=0)  # loads the ROM with them; the restored state replaces everything else
            moves = self._pong.action_mapping[list(self._moves)]  # the moves a frame that sticks repeats
            for _ in range(PRIMING_FRAMES):  # (arena.worlds.pong.copies)
                self.ale.act(moves)
        elif saved is not None:
            self._pong.load(None)
        self.ale.setFloat("repeat_action_probability", self.repeat_action_probability)
        if saved is not None:
            self._pong.restore_full_state(saved)

    def _save_emulator(self) -> Any:
        return self._pong.clone_full_state() if self._pong.loaded else None

    def _read_screen(self, buffer: np.ndarray) -> None:
        self._pong.frames.screen(buffer)

    def observation_space(self, agent: Side) -> spaces.Space:
        return self._space

    def action_space(self, agent: Side) -> spaces.Space:
        return self._actions

    def reset(self, seed: int | None = None, options: dict | None = None):
        """A new game; ``options={"opening": ...}`` plays an opening first (:mod:`arena.worlds.pong.opening`).
        Under the fair timing the left player's first observation is a peek (docs/seats.md)."""
        observations, infos = self.start(seed, options)
        if self.staggered:
            self._peek_left()
        observations["left"] = self._left_observation()
        return observations, infos

    def start(self, seed: int | None = None, options: dict | None = None):
        """:meth:`reset` for play in turns: the observation of the player who decides first, and every
        player's info; the second player's observation comes from :meth:`first_turn`."""
        if self._closed:
            raise RuntimeError("the env is closed")
        opening = opening_frames(env_input.reset_options(options).get("opening"), self.frame_skip)
        if seed is not None:
            self.np_random = seeding.np_random(seed)[0]
        if seed is None and not self._pong.loaded:  # the ROM of an unseeded first game, without sticky actions
            self.ale.setFloat("repeat_action_probability", self._rom_sticky)
            self._pong.load(None)
            self.ale.setFloat("repeat_action_probability", self.repeat_action_probability)
        sticky = bool(self._rom_sticky or self.repeat_action_probability)
        self._start_state.reset(
            seed, sticky, lambda seed: self._pong.reset(seed=seed), self._save_emulator, self._pong.restore_full_state
        )
        if seed is not None:  # the ROM the game runs on has the sticky actions of the settings
            self._rom_sticky = self.repeat_action_probability
        self.perception.reset(seed)
        if self.staggered:
            self._left_perception.reset(None if seed is None else derive_seed(seed, "left", "perception"))
        for moves in opening:  # both paddles, in pong_v3's player order
            self.ale.act(self._pong.moves[moves])
        self._moves = opening[-1] if opening else NOOPS  # a reset leaves NOOPs
        self.scoreboard.reset(self.ale.getRAM())
        self.agents = list(SIDES)
        self._look()
        self._left_frame = self._frame
        return {"right": self._right_observation()}, {side: self.scoreboard.info(side) for side in SIDES}

    def first_turn(self, action: int) -> Observation:
        """The right player moves (fair timing): one frame runs with its move and the left's move of the last
        step; the left player's observation of the court after it."""
        if not self.agents:
            self._refuse_play()
        self._move_right(action)
        self._play_frames(1)
        self._look_left()
        self._frame = self._left_frame  # the emulator's screen now (None: grabbed when asked for)
        return self._left_observation()

    def second_turn(self, action: int) -> Step:
        """The left player moves (fair timing), the step's other frames run: :meth:`step`'s results, the left
        observation :meth:`first_turn`'s unless the game ended (then a peek)."""
        if not self.agents:
            self._refuse_play()
        return self._second_move(action, peek=False)

    def step(self, actions: dict[Side, int]) -> Step:
        """Both players' moves at once (``{"right": a, "left": b}``): the fair timing's step with the left
        player shown a peek, or the simultaneous step (docs/seats.md)."""
        if not self.agents:
            self._refuse_play()
        if not isinstance(actions, dict) or len(actions) != 2 or "right" not in actions or "left" not in actions:
            raise ValueError(f"a step takes both players' actions, {{'right': a, 'left': b}}, got {actions!r}")
        right, left = actions["right"], env_input.discrete_action(actions["left"], len(ACTION_NAMES))
        if self.staggered:
            self._move_right(right)
            self._play_frames(1)
            return self._second_move(left, peek=True)
        in_play = self.perception.ball_visible
        self._moves = (  # both paddles, in pong_v3's player order (right, left)
            emulator_action(right, self.serve, in_play),
            emulator_action(left, self.serve, in_play),
        )
        self._step_reward, self._game_over = 0.0, False
        self._play_frames(self.frame_skip)
        return self._end_step(peek=False)

    def _move_right(self, action: int) -> None:
        """The right player's move starts a step."""
        self._moves = (emulator_action(action, self.serve, self.perception.ball_visible), self._moves[1])
        self._step_reward, self._game_over = 0.0, False

    def _second_move(self, action: int, peek: bool) -> Step:
        """The left player's move (its serve waits until neither its court nor the step's first shows the
        ball: docs/seats.md) and the step's other frames (fair timing)."""
        in_play = self._left_perception.ball_visible or self.perception.ball_visible
        self._moves = (self._moves[0], emulator_action(action, self.serve, in_play))
        if not self._game_over:
            self._play_frames(self.frame_skip - 1)
        return self._end_step(peek)

    def _play_frames(self, count: int) -> None:
        """``count`` emulator frames with the current moves, what pong_v3's step does per frame without its
        frame grab; Pong ends on the frame whose point makes 21, so no other frame can end the game."""
        act, moves = self._pong.frames.act, self._moves
        for _ in range(count):
            reward = act(moves)  # the right player's
            if reward:
                self._step_reward += reward
                if self.ale.game_over():
                    self._game_over = True
                    return

    def _end_step(self, peek: bool) -> Step:
        """Score the step and see its court; ``peek``: the left player's observation is a peek (always
        under the fair timing when a game ends)."""
        self._look()
        right_reward = self.scoreboard.record(self._step_reward, self.ale.getRAM)
        terminated = self._game_over or self.scoreboard.decided
        truncated = self.scoreboard.capped
        if not self.staggered:
            self._left_frame = self._frame
        elif peek or terminated or truncated:
            self._peek_left()
        observations = {"right": self._right_observation(), "left": self._left_observation()}
        rewards_out = {"right": right_reward, "left": -right_reward}
        infos = {side: self.scoreboard.info(side) for side in SIDES}
        if terminated or truncated:
            self.agents = []
        return observations, rewards_out, dict.fromkeys(SIDES, terminated), dict.fromkeys(SIDES, truncated), infos

    def _look_left(self) -> None:
        """What the left player sees of the emulator's screen now (fair timing)."""
        self._pong.frames.screen(self._left_screen)
        self._left_perception.update_screen(self._left_screen)
        self._left_frame = self.ale.getScreenRGB() if self.pixels else None

    def _peek_left(self) -> None:
        """The left player sees the court one frame on, emulated with the moves held, and the emulator goes
        back (docs/seats.md); a restored state keeps the peeked screen, so this step's frame is grabbed first."""
        self._latest_frame()
        saved = self.ale.cloneState()
        self._pong.frames.act(self._moves)
        self._look_left()
        self.ale.restoreState(saved)

    def observe(self, side: Side) -> Observation:
        """What ``side`` saw last (the left player, between :meth:`start` and :meth:`first_turn`: no court)."""
        return self._right_observation() if side == "right" else self._left_observation()

    def _right_observation(self) -> Observation:
        """The emulator's frame, read-only: the left player's mirror may be built from it."""
        frame = None
        if self.pixels:
            frame = self._latest_frame()
            frame.setflags(write=False)
        return observation(self.obs_type, self.perception.features_array("right"), frame, "right")

    def _left_observation(self) -> Observation:
        """From the frame the left player saw; its mirror is built only if read (``LazyPixels``)."""
        frame = None
        if self.pixels:
            assert self._left_frame is not None
            frame = self._left_frame
            frame.setflags(write=False)
        return observation(self.obs_type, self._left_perception.features_array("left"), frame, "left")

    @property
    def fingerprint(self) -> str:
        """The game's fingerprint so far (:mod:`arena.worlds.pong.scoreboard`)."""
        return self.scoreboard.fingerprint

    def state(self) -> np.ndarray:
        """PettingZoo's global state (:attr:`state_space`): the latest frame, not mirrored (a copy)."""
        return self._latest_frame().copy()

    def render(self) -> np.ndarray | None:
        return self._latest_frame().copy() if self.render_mode == "rgb_array" else None

    def clone_state(self) -> tuple[Any, tuple[int, int], tuple, Any]:
        """The game's state, for :meth:`restore_state` in this or another arena: the emulator's (ball,
        paddles, score), the moves it was last told (the left one is held into the next step), the score
        and what the players perceived (the ball's last positions, the draws of its velocity's noise)."""
        perceptions = copy.deepcopy((self.perception, self._left_perception))
        return self._pong.clone_state(), self._moves, self.scoreboard.saved(), perceptions

    def restore_state(self, state: tuple[Any, tuple[int, int], tuple, Any]) -> None:
        """The game at ``state``, played on; the observations and :meth:`state` stay the last step's till the next."""
        if self._closed:
            raise RuntimeError("the env is closed")
        self._latest_frame()
        emulator, self._moves, scoreboard, perceptions = state
        self.perception, self._left_perception = copy.deepcopy(perceptions)
        self._pong.restore_state(emulator)
        self.scoreboard.restore(scoreboard)
        self.agents = [] if self.ale.game_over() or self.scoreboard.decided or self.scoreboard.capped else list(SIDES)

    def _refuse_play(self) -> NoReturn:
        if self._closed:
            raise RuntimeError("the env is closed")
        self._pong.check_loaded()
        raise RuntimeError("the game is over: reset the env for the next")

    def close(self) -> None:
        """The arena plays no more (the emulator draws no window to close)."""
        self.agents, self._closed = [], True
