"""The two-player emulator: its ALE loaded with the ROM once per seed, and its per-frame calls without the
Python wrapper's per-call conversions.

:class:`TwoPlayerPong` is the emulator core of ``pettingzoo.atari.pong_v3`` (``ParallelAtariEnv``: the ALE,
Pong's classic two-player mode, its minimal action set, its seeding and resets) without the ROM loads whose
state is thrown away: ``ParallelAtariEnv.__init__`` loads the ROM, seeds (loading it again) and the first
seeded reset loads it a third time, each load rebuilding the whole emulator from the ALE's settings. Here
the ROM is loaded by the first reset, with that reset's seed, so an env and its first game load it once and
the emulator then is the one ``pong_v3``'s first reset with the same seed starts (``tests/test_pong.py``
compares their RAM frame by frame, ``tests/test_rom_loads.py``).

PettingZoo's two-player ALE (``multi_agent_ale_py``) is a C library behind a ctypes wrapper whose ``act``
turns its argument into a numpy array, asks the emulator how many players it has, allocates a reward array
and converts both arrays to ctypes, every frame; ``getScreen`` converts its buffer likewise. An arena calls
them four and more times per agent step, so :class:`FrameCalls` makes every conversion once: one C array per
pair of moves, one reward array, the screen buffers' addresses. The emulator does exactly what the wrapper's
calls make it do (``tests/test_pong.py`` plays one game both ways).
"""

from __future__ import annotations

import ctypes
import os
from collections.abc import Callable, Mapping

import ale_py
import numpy as np
from gymnasium.utils import seeding
from multi_agent_ale_py.ale_python_interface import ALEInterface, ale_lib
from pettingzoo.atari.pong.pong import avaliable_2p_versions

MovePair = tuple[int, int]  # (right, left) indices into Pong's minimal action set
ROMS_DIR = os.path.join(os.path.dirname(ale_py.__file__), "roms")  # ale_py's ROMs, which pong_v3 plays too
CLASSIC_MODE = avaliable_2p_versions["classic"]  # pong_v3's two-player game


class TwoPlayerPong:
    """The two-player ALE of ``pong_v3`` on the ROM at ``rom_path``, which the first :meth:`reset` loads
    (:meth:`load`); the ALE's settings (``repeat_action_probability``) are read when it loads the ROM. Once
    loaded, :attr:`moves` maps each pair of moves (indices into the minimal action set) to its emulator
    actions, and :attr:`frames` makes its frame calls."""

    def __init__(self, rom_path: str = os.path.join(ROMS_DIR, "pong.bin")) -> None:
        ALEInterface.setLoggerMode(ALEInterface.Logger.Error)
        self.ale = ALEInterface()
        self.ale.setFloat("repeat_action_probability", 0.0)
        self.rom_path = rom_path
        self.loaded = False
        self.action_mapping = np.zeros(0, np.intc)  # the minimal action set, once loaded
        self.moves: dict[MovePair, np.ndarray] = {}
        self._frames: FrameCalls | None = None

    def load(self, seed: int | None) -> None:
        """Load the ROM with its random generator seeded by ``seed`` (None: a random seed), in Pong's classic
        two-player mode, as ``ParallelAtariEnv`` seeds."""
        _, seed = seeding.np_random(seed)
        self.ale.setInt("random_seed", seed)
        self.ale.loadROM(self.rom_path)
        self.ale.setMode(CLASSIC_MODE)
        self.action_mapping = self.ale.getMinimalActionSet()
        minimal = range(len(self.action_mapping))
        self.moves = {(a, b): self.action_mapping[[a, b]] for a in minimal for b in minimal}
        self._frames = FrameCalls(self.ale, self.moves)
        self.loaded = True

    @property
    def frames(self) -> FrameCalls:
        """The frame calls of the loaded ROM."""
        self.check_loaded()
        assert self._frames is not None  # made by load
        return self._frames

    def reset(self, seed: int | None = None) -> None:
        """A new game, on the ROM loaded again with ``seed`` if given (and on the first reset)."""
        if seed is not None or not self.loaded:
            self.load(seed)
        self.ale.reset_game()

    def check_loaded(self) -> None:
        """Raise unless the ROM is loaded: the C++ emulator crashes the process when played without one."""
        if not self.loaded:
            raise RuntimeError("the env is played once reset (its first reset loads the ROM)")

    def clone_state(self) -> np.ndarray:
        """The emulator's state without its random generator (``ParallelAtariEnv.clone_state``)."""
        return self._encoded(self.ale.cloneState)

    def restore_state(self, state: np.ndarray) -> None:
        self._restore(state, self.ale.restoreState)

    def clone_full_state(self) -> np.ndarray:
        """The emulator's state with its random generator (``ParallelAtariEnv.clone_full_state``)."""
        return self._encoded(self.ale.cloneSystemState)

    def restore_full_state(self, state: np.ndarray) -> None:
        self._restore(state, self.ale.restoreSystemState)

    def _encoded(self, clone: Callable[[], int]) -> np.ndarray:
        self.check_loaded()
        state = clone()
        encoded = self.ale.encodeState(state)
        self.ale.deleteState(state)
        return encoded

    def _restore(self, encoded: np.ndarray, restore: Callable[[int], None]) -> None:
        self.check_loaded()
        state = self.ale.decodeState(encoded)
        restore(state)
        self.ale.deleteState(state)


class FrameCalls:
    """``act`` and ``screen`` of one two-player ALE, for the pairs of moves of ``actions`` (each pair's two
    emulator actions, in the emulator's player order)."""

    def __init__(self, ale: ALEInterface, actions: Mapping[MovePair, np.ndarray]) -> None:
        self._ale = ale  # the emulator the pointer belongs to stays alive with this
        self._obj = ale.obj
        self._rewards = (ctypes.c_int * 2)()
        self._rewards_at = ctypes.addressof(self._rewards)
        self._moves = {pair: (ctypes.c_int * 2)(*(int(action) for action in both)) for pair, both in actions.items()}
        self._moves_at = {pair: ctypes.addressof(both) for pair, both in self._moves.items()}

    def act(self, moves: MovePair) -> int:
        """One frame with these moves; the right player's reward (the emulator's first player)."""
        ale_lib.actMulti(self._obj, self._moves_at[moves], self._rewards_at)
        return self._rewards[0]

    def screen(self, buffer: np.ndarray) -> None:
        """The emulator's palette-index screen into ``buffer`` (C-contiguous uint8, 210x160)."""
        ale_lib.getScreen(self._obj, buffer.ctypes.data)
