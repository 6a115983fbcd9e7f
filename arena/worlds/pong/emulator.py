"""The two-player emulator's per-frame calls without the Python wrapper's per-call conversions.

PettingZoo's two-player ALE (``multi_agent_ale_py``) is a C library behind a ctypes wrapper whose ``act``
turns its argument into a numpy array, asks the emulator how many players it has, allocates a reward array
and converts both arrays to ctypes, every frame; ``getScreen`` converts its buffer likewise. An arena calls
them four and more times per agent step, so :class:`FrameCalls` makes every conversion once: one C array per
pair of moves, one reward array, the screen buffers' addresses. The emulator does exactly what the wrapper's
calls make it do (``tests/test_pong.py`` plays one game both ways).
"""

from __future__ import annotations

import ctypes
from collections.abc import Mapping

import numpy as np
from multi_agent_ale_py.ale_python_interface import ALEInterface, ale_lib

MovePair = tuple[int, int]  # (right, left) indices into Pong's minimal action set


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
