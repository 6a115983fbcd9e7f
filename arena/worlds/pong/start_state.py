"""Seeded resets that restore the emulator's start state instead of loading the ROM again.

ale_py's and PettingZoo's Atari envs load the ROM on every seeded reset (``loadROM``, the time of many agent
steps: docs/benchmarks.md, "seeded reset"), because the ALE seeds its random generator when it loads a ROM.
That generator decides only which frames of sticky actions stick. Without sticky actions
(``repeat_action_probability`` 0: the paper's protocol and the arena's default) it is never drawn, and
every seed starts the very same emulator state. So :class:`StartState` keeps the full state (the one the
env's copies carry, :mod:`arena.worlds.pong.copies`) that the first seeded reset left; a later seeded
reset runs the ALE's own reset sequence without loading the ROM (an unseeded reset: it also
sets what the ALE keeps outside its saved state, the last input events, which left over from the game
before would change two RAM bytes of the two-player ALE's first step) and restores that state over it.
With sticky actions every seeded reset loads the ROM. ``tests/test_start_state.py`` checks
that the game after a restoring reset is the game after a ROM-loading one, RAM byte for RAM byte, step
by step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any


class StartState:
    """The emulator's full state right after a seeded reset loaded the ROM without sticky actions."""

    def __init__(self) -> None:
        self._saved: Any | None = None

    def reset(
        self,
        seed: int | None,
        sticky: bool,
        reset: Callable[[int | None], object],
        save: Callable[[], Any],
        restore: Callable[[Any], None],
    ) -> None:
        """Start a new game with the env's own emulator reset ``reset(seed)`` (which loads the ROM when
        given a seed), ``save`` and ``restore`` of its full state: a seeded game without sticky actions
        (``sticky`` false: neither the loaded ROM nor the next one has them), once a ROM-loading reset
        has been saved, restores that over ``reset(None)`` instead."""
        if seed is not None and not sticky and self._saved is not None:
            reset(None)
            restore(self._saved)
            return
        reset(seed)
        if seed is not None and not sticky:
            self._saved = save()
