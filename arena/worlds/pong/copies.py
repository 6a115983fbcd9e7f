"""Copies of a Pong env: ``copy.deepcopy``, ``copy.copy`` and ``pickle`` give an independent env at the
same state.

An env's Python state (perception, scoreboard, the latest frame, its settings) is copied as any object's.
Its ALE emulator is a C++ object behind a pointer, which a plain copy would share (stepping the copy
would move the original, and the two would free it twice), so the emulator is never copied: the copy
starts a new one with the same settings and restores the original's full state into it (RAM, CPU, TIA
and the random generator of sticky actions: ``cloneSystemState`` on the two-player ALE,
``cloneState(include_rng=True)`` on ale_py, as PettingZoo's and Gymnasium's Atari envs offer). Stepping
copy and original with the same actions then gives the same observations, and stepping one leaves the
other as it was. This is what SuperSuit's vector envs need: they copy an env by pickling it.

One thing the ALE's saved state leaves out: with sticky actions, a frame that sticks repeats the move the
emulator applied last, which it keeps outside that state (``StellaEnvironment``'s ``m_player_a_action``
and ``m_player_b_action``). So a copy of an env with sticky actions first plays the env's last requested
moves for :data:`PRIMING_FRAMES` frames on its new emulator, then restores the state over them: it
repeats what the original repeats unless every frame of the original's last step stuck (probability
``p ** frame_skip`` per paddle: 1/256 at Machado et al.'s 0.25 and frame skip 4), when the two may part
on the next frames that stick. Without sticky actions (the default, and the paper's protocol) a copy is
exact.
"""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from typing import Any, ClassVar, Self

_SAVED_EMULATOR = "_saved_emulator"  # the key of the emulator's state in a pickled env's state
PRIMING_FRAMES = 64  # a move stays unapplied after all of them with probability p ** 64 (5e-39 at p = 0.25)


class EmulatorCopies(ABC):
    """Mixin for an env holding an ALE emulator in the attributes :attr:`_EMULATOR`: its copies and pickles
    carry the emulator's state (:meth:`_save_emulator`) instead, and rebuild the emulator from it
    (:meth:`_start_emulator`, which the env's ``__init__`` also calls, without a state)."""

    _EMULATOR: ClassVar[tuple[str, ...]]  # the attributes that hold (parts of) the emulator

    @abstractmethod
    def _save_emulator(self) -> Any:
        """The emulator's full state, as a picklable value."""

    @abstractmethod
    def _start_emulator(self, saved: Any | None = None) -> None:
        """Start a new emulator from the env's settings, at ``saved`` (a :meth:`_save_emulator`) if given."""

    def __getstate__(self) -> dict[str, Any]:
        state = {name: value for name, value in self.__dict__.items() if name not in self._EMULATOR}
        state[_SAVED_EMULATOR] = self._save_emulator()
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        state = dict(state)
        saved = state.pop(_SAVED_EMULATOR)
        self.__dict__.update(state)
        self._start_emulator(saved)

    def __copy__(self) -> Self:
        """A deep copy: a shallow one would share the perception and scoreboard between two emulators."""
        return copy.deepcopy(self)
