"""Atari Pong for two players on PettingZoo's two-player ALE (``pettingzoo.atari.pong_v3``).

Every player gets the right-hand (green) paddle's interface: the actions of :mod:`arena.worlds.pong.actions`,
the observations of :mod:`arena.worlds.pong.observation` and the points of :mod:`arena.worlds.pong.scoreboard`.

Timing
    The emulator reads the paddles on alternate frames: the right paddle moves on odd frames and the left on
    even ones, each from the input of the frame before (``benchmarks/side_phase.py``). Two schedules of an
    agent step of ``frame_skip`` frames:

    * ``"fair"`` (the default): the players decide in turn. The right player decides on the court after the
      last step and its move starts at once; one frame runs (the left's move of the last step still held);
      then the left player decides on the court after that frame, and the other ``frame_skip - 1`` frames
      run with both new moves. Each player decides on a court as old, relative to the frames its paddle is
      read on, as the other's, and each move is held for ``frame_skip`` frames. The right player's timing is
      that of :class:`~arena.worlds.pong.vs_cpu.PongVsCPU`.
    * ``"simultaneous"``: both players decide on the same court and both moves start on the same frame, as
      in ``pong_v3``; the left paddle then moves one frame later after each decision than the right.

    The turn order is the game: :meth:`PongArena.start`, :meth:`PongArena.first_turn` and
    :meth:`PongArena.second_turn` play it, and so do the AEC env (:mod:`arena.worlds.pong.turns`) and the
    game loop. A parallel :meth:`PongArena.step` takes both moves at once, so under the fair timing it
    shows the left player the court one frame ahead, emulated on a saved state with the right player's move
    held and restored after (a *peek*). The screen of a frame depends on that frame's inputs only where the
    ball meets a paddle, so a parallel game is the turn-order game but in those few frames, where the left
    player sees the ball as the right player's held move would place it.
"""

from __future__ import annotations

import os
from typing import Any, ClassVar

import ale_py
import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from arena.core.seeds import derive_seed
from arena.core.sides import SIDES, Side
from arena.worlds.pong.actions import ACTION_NAMES, PLAIN_ACTIONS, STAY, emulator_action
from arena.worlds.pong.copies import PRIMING_FRAMES, EmulatorCopies
from arena.worlds.pong.emulator import FrameCalls, TwoPlayerPong
from arena.worlds.pong.observation import FRAME_SHAPE, Observation, holds_frame, observation, observation_space
from arena.worlds.pong.opening import opening_frames
from arena.worlds.pong.perception import PongPerception
from arena.worlds.pong.scoreboard import DEFAULT_MAX_STEPS, Scoreboard
from arena.worlds.pong.screen import EmulatorScreen
from arena.worlds.pong.start_state import StartState

ROMS_DIR = os.path.join(os.path.dirname(ale_py.__file__), "roms")
NOOPS = (PLAIN_ACTIONS[STAY], PLAIN_ACTIONS[STAY])  # both paddles still, in Pong's minimal action set
TIMINGS = ("fair", "simultaneous")  # the schedules of a step (the module docstring)
TURN_ORDER: tuple[Side, Side] = ("right", "left")  # who decides first and second in a step of the fair timing
Step = tuple[dict[Side, Observation], dict[Side, float], dict[Side, bool], dict[Side, bool], dict[Side, dict[str, Any]]]


class PongArena(EmulatorScreen, EmulatorCopies, ParallelEnv):
    """Two-player Pong on ``pettingzoo.atari.pong_v3``; agents ``"right"`` (green) and ``"left"`` (orange),
    the seats' names throughout the arena (PettingZoo's API test recommends numbered names; a number would not
    say which paddle). Deep copies and pickles are independent arenas at the same state
    (:mod:`arena.worlds.pong.copies`).

    ## Action Space

    ``Discrete(3)`` for each player: stay, up, down, serving automatically (:mod:`arena.worlds.pong.actions`).

    ## Observation Space

    Egocentric, by ``obs_type`` (:mod:`arena.worlds.pong.observation`): ``"rgb"`` (the default) the frame,
    ``Box(0, 255, (210, 160, 3), uint8)``; ``"grayscale"`` ``Box(0, 255, (210, 160), uint8)``; ``"features"``
    the perception's ``Box(7)``; ``"dict"`` both, ``{"pixels", "features"}``, what the arena's players read.
    :meth:`state` is the unmirrored frame (:attr:`state_space`). The perception reads the emulator's
    palette-index screen; the RGB frame is grabbed every step only when observations hold it or
    ``render_mode="rgb_array"``, and on demand by :meth:`state`.

    ## Rewards

    +1 to the player whose opponent misses, −1 to the one who misses (:mod:`arena.worlds.pong.scoreboard`).

    ## Episode End

    Terminated when a player reaches ``points_to_win``; truncated after ``max_cycles`` steps (PettingZoo's
    name for the cap).

    ## Arguments

    | Parameter | Type | Default | Description |
    |---|---|---|---|
    | ``obs_type`` | str | ``"rgb"`` | ``"rgb"``, ``"grayscale"``, ``"features"`` or ``"dict"`` |
    | ``timing`` | str | ``"fair"`` | ``"fair"`` or ``"simultaneous"`` (the module docstring) |
    | ``frame_skip`` | int | 4 | emulator frames a step lasts, rewards summed |
    | ``points_to_win`` | int | 21 | the points that end a game |
    | ``max_cycles`` | int | 16 000 | the step cap |
    | ``render_mode`` | str or None | None | ``"rgb_array"``: the emulator's frame |
    | ``serve`` | bool | True | FIRE added while no ball is in play |
    | ``repeat_action_probability`` | float | 0.0 | sticky actions (Machado et al. 2018), from the next seeded reset |
    | ``pixels`` | bool | True | with ``obs_type="dict"``: whether it holds the frame (the features are the same) |

    ``info`` holds numbers only, as numpy scalars: ``points``, ``opponent_points``, ``steps`` and
    ``truncated_by_step_cap`` (each player's own points first). The game's :attr:`fingerprint` is read from
    the env.
    """

    _EMULATOR = ("_pong", "ale", "_frames")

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
        if frame_skip < 1:
            raise ValueError("frame_skip must be positive")
        if timing not in TIMINGS:
            raise ValueError(f"timing must be one of {', '.join(TIMINGS)}, got {timing!r}")
        self.frame_skip, self.render_mode = frame_skip, render_mode
        self.obs_type, self.pixels = obs_type, holds_frame(obs_type, pixels)
        self.serve = serve
        self.timing = timing
        self.staggered = timing == "fair"  # the players decide in turn within a step (TURN_ORDER)
        self.turn_order = TURN_ORDER
        self.possible_agents: list[Side] = list(SIDES)
        self.agents: list[Side] = []
        self.repeat_action_probability = repeat_action_probability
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
        """pong_v3's two-player emulator core (:class:`~arena.worlds.pong.emulator.TwoPlayerPong`), whose
        first reset loads the ROM; at ``saved`` if given (:class:`~arena.worlds.pong.copies.EmulatorCopies`;
        None also for a copy of an arena never reset).

        The arena acts on its ALE directly and grabs one screen per agent step, not one per emulator frame;
        pong_v3's public parallel_env adds AEC round-trip wrappers that cost more than the whole perception
        (benchmarks/throughput.py). The ALE reads ``repeat_action_probability`` when a seed loads the ROM,
        so the arena's sticky actions start with the next seeded reset, and a copy of an arena that had one
        loads the ROM with them before it restores the state."""
        self._pong = TwoPlayerPong(os.path.join(ROMS_DIR, "pong.bin"))
        self.ale = self._pong.ale
        self._frames: FrameCalls | None = None  # once the ROM is loaded (_start_frames)
        if self._rom_sticky:
            self.ale.setFloat("repeat_action_probability", self._rom_sticky)
            self._pong.reset(seed=0)  # loads the ROM with them; the restored state replaces everything else
            self._start_frames()
            moves = self._pong.action_mapping[list(self._moves)]  # the moves a frame that sticks repeats
            for _ in range(PRIMING_FRAMES):  # (arena.worlds.pong.copies)
                self.ale.act(moves)
        elif saved is not None:
            self._pong.load(None)
            self._start_frames()
        self.ale.setFloat("repeat_action_probability", self.repeat_action_probability)
        if saved is not None:
            self._pong.restore_full_state(saved)

    def _start_frames(self) -> None:
        """The emulator actions of every pair of moves, mapped once, not every step, and the frame calls on
        them: the loaded ROM's minimal action set."""
        minimal = range(len(self._pong.action_mapping))
        self._ale_actions = {(a, b): self._pong.action_mapping[[a, b]] for a in minimal for b in minimal}
        self._frames = FrameCalls(self.ale, self._ale_actions)

    def _save_emulator(self) -> Any:
        return self._pong.clone_full_state() if self._pong.loaded else None

    def _read_screen(self, buffer: np.ndarray) -> None:
        self._emulator_frames().screen(buffer)

    def _emulator_frames(self) -> FrameCalls:
        """The frame calls of the loaded ROM (the first reset loads it)."""
        self._pong.check_loaded()
        assert self._frames is not None  # started with the ROM (start, _start_emulator)
        return self._frames

    def observation_space(self, agent: Side) -> spaces.Space:
        return self._space

    def action_space(self, agent: Side) -> spaces.Space:
        return self._actions

    def reset(self, seed: int | None = None, options: dict | None = None):
        """A new game; ``options={"opening": ...}`` plays an opening first (:mod:`arena.worlds.pong.opening`).
        Under the fair timing the left player's first observation is a peek (the module docstring)."""
        observations, infos = self.start(seed, options)
        if self.staggered:
            self._peek_left()
        observations["left"] = self._left_observation()
        return observations, infos

    def start(self, seed: int | None = None, options: dict | None = None):
        """:meth:`reset` for play in turns: the observation of the player who decides first, and every
        player's info; the second player's observation comes from :meth:`first_turn`."""
        if seed is None and not self._pong.loaded:  # the ROM of an unseeded first game, without sticky actions
            self.ale.setFloat("repeat_action_probability", self._rom_sticky)
            self._pong.load(None)
            self.ale.setFloat("repeat_action_probability", self.repeat_action_probability)
        sticky = bool(self._rom_sticky or self.repeat_action_probability)
        self._start_state.reset(
            seed, sticky, lambda seed: self._pong.reset(seed=seed), self._save_emulator, self._pong.restore_full_state
        )
        if self._frames is None:
            self._start_frames()
        if seed is not None:  # the ROM the game runs on has the sticky actions of the settings
            self._rom_sticky = self.repeat_action_probability
        self.perception.reset(seed)
        if self.staggered:
            self._left_perception.reset(None if seed is None else derive_seed(seed, "left", "perception"))
        self.scoreboard.reset()
        self.agents = list(SIDES)
        opening = opening_frames((options or {}).get("opening"), self.frame_skip)
        for moves in opening:  # both paddles, in pong_v3's player order
            self.ale.act(self._ale_actions[moves])
        self._moves = opening[-1] if opening else NOOPS  # a reset leaves NOOPs
        self._look()
        self._left_frame = self._frame
        return {"right": self._right_observation()}, {side: self.scoreboard.info(side) for side in SIDES}

    def first_turn(self, action: int) -> Observation:
        """The right player moves (fair timing): one frame runs with its move and the left's move of the last
        step; the left player's observation of the court after it."""
        self._move_right(action)
        self._play_frames(1)
        self._look_left()
        self._frame = self._left_frame  # the emulator's screen now (None: grabbed when asked for)
        return self._left_observation()

    def second_turn(self, action: int) -> Step:
        """The left player moves (fair timing): the step's other frames run with both moves; the step's
        results as :meth:`step` returns them, whose left observation is the one :meth:`first_turn` gave
        unless the game ended (then a peek: the court it ended on, one frame on)."""
        self._move_left(action)
        if not self._game_over:
            self._play_frames(self.frame_skip - 1)
        return self._end_step(peek=False)

    def step(self, actions: dict[Side, int]) -> Step:
        """Both players' moves at once: the fair timing's step with the left player shown a peek, or the
        simultaneous step (the module docstring)."""
        if self.staggered:
            self._move_right(actions.get("right", STAY))
            self._play_frames(1)
            self._move_left(actions.get("left", STAY))
            if not self._game_over:
                self._play_frames(self.frame_skip - 1)
            return self._end_step(peek=True)
        in_play = self.perception.ball_visible
        self._moves = (  # both paddles, in pong_v3's player order (right, left)
            emulator_action(actions.get("right", STAY), self.serve, in_play),
            emulator_action(actions.get("left", STAY), self.serve, in_play),
        )
        self._step_reward, self._game_over = 0.0, False
        self._play_frames(self.frame_skip)
        return self._end_step(peek=False)

    def _move_right(self, action: int) -> None:
        """The right player's move starts a step."""
        self._moves = (emulator_action(action, self.serve, self.perception.ball_visible), self._moves[1])
        self._step_reward, self._game_over = 0.0, False

    def _move_left(self, action: int) -> None:
        """The left player's move. Its serve (:func:`~arena.worlds.pong.actions.emulator_action`) waits until
        neither its court nor the step's first shows the ball: the left paddle's frames can show the ball
        hidden by the court's bottom edge for one step of a rally, and a FIRE then moves the ball."""
        in_play = self._left_perception.ball_visible or self.perception.ball_visible
        self._moves = (self._moves[0], emulator_action(action, self.serve, in_play))

    def _play_frames(self, count: int) -> None:
        """``count`` emulator frames with the current moves, what pong_v3's step does per frame without its
        frame grab; Pong ends on the frame whose point makes 21, so no other frame can end the game."""
        act, moves = self._emulator_frames().act, self._moves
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
        terms = dict.fromkeys(SIDES, terminated)
        truncs = dict.fromkeys(SIDES, truncated)
        if terminated or truncated:
            self.agents = []
        return observations, rewards_out, terms, truncs, infos

    def _look_left(self) -> None:
        """What the left player sees of the emulator's screen now (fair timing)."""
        self._emulator_frames().screen(self._left_screen)
        self._left_perception.update_screen(self._left_screen)
        self._left_frame = self.ale.getScreenRGB() if self.pixels else None

    def _peek_left(self) -> None:
        """The left player sees the court one frame on, emulated with the current moves held, and the
        emulator goes back to now. A restored state keeps the peeked screen, so this step's frame is grabbed
        first. With sticky actions the peeked frame draws from the emulator's generator of sticky actions,
        which no saved state of the two-player ALE brings back: a parallel game then parts from the game in
        turns (each is reproducible from its seed)."""
        self._latest_frame()
        saved = self.ale.cloneState()
        self._emulator_frames().act(self._moves)
        self._look_left()
        self.ale.restoreState(saved)

    def observe(self, side: Side) -> Observation:
        """What ``side`` saw last: under the fair timing, the left player's observation after :meth:`start`
        and before :meth:`first_turn` is of a court it has not seen yet (no ball, both paddles at mid-court)."""
        return self._right_observation() if side == "right" else self._left_observation()

    def _right_observation(self) -> Observation:
        """The right player's frame is the emulator's, made read-only here so that nothing (the right player
        included) can change what the left player's mirror may be built from."""
        frame = None
        if self.pixels:
            frame = self._latest_frame()
            frame.setflags(write=False)
        return observation(self.obs_type, self.perception.features_array("right"), frame, "right")

    def _left_observation(self) -> Observation:
        """The left player's, from the frame it saw (this step's, simultaneously timed); in a dict its
        mirrored frame is only built if read (:class:`~arena.worlds.pong.observation.LazyPixels`)."""
        frame = None
        if self.pixels:
            assert self._left_frame is not None
            frame = self._left_frame
            frame.setflags(write=False)
        return observation(self.obs_type, self._left_perception.features_array("left"), frame, "left")

    @property
    def fingerprint(self) -> str:
        """The game's fingerprint so far (:meth:`~arena.worlds.pong.scoreboard.Scoreboard.record`)."""
        return self.scoreboard.fingerprint

    def state(self) -> np.ndarray:
        """PettingZoo's global state (:attr:`state_space`): the latest frame as the emulator drew it, not
        mirrored for either player (a copy)."""
        return self._latest_frame().copy()

    def render(self) -> np.ndarray | None:
        return self._latest_frame().copy() if self.render_mode == "rgb_array" else None

    def clone_state(self) -> tuple[Any, tuple[int, int]]:
        """The game's state, for :meth:`restore_state` in this or another arena: the emulator's (ball,
        paddles, score) and the moves it was last told (under the fair timing the left player's move is held
        into the next step's first frame)."""
        return self._pong.clone_state(), self._moves

    def restore_state(self, state: tuple[Any, tuple[int, int]]) -> None:
        """The game at ``state``; the observations and :meth:`state` stay those of the last step until the
        next."""
        self._latest_frame()
        emulator, self._moves = state
        self._pong.restore_state(emulator)

    def close(self) -> None:
        """Nothing to close: the emulator draws no window."""
