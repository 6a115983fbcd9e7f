"""What a Pong env reads of its emulator's screen each step, shared by both Pong envs.

The perception reads the emulator's palette-index screen (``ale.getScreen``, into one buffer reused every
step), never the RGB frame (``getScreenRGB``, a new array each call and many times slower:
docs/benchmarks.md times both). The RGB frame is grabbed every step only when pixels may be read (the
env's ``pixels``: its observations hold the frame; or ``render_mode="rgb_array"``), and otherwise on demand
(:meth:`EmulatorScreen._latest_frame`) while the emulator still shows that step: for ``state()``,
``render()``, before a state is restored and before a copy (whose new emulator has not drawn it).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from arena.worlds.pong.observation import FRAME_SHAPE
from arena.worlds.pong.perception import PongPerception


class EmulatorScreen:
    """Mixin for a Pong env with an emulator ``ale``, a :class:`PongPerception`, ``pixels`` and
    ``render_mode``: :meth:`_look` once per step, :meth:`_latest_frame` wherever the step's RGB frame is
    needed. Put it before :class:`~arena.worlds.pong.copies.EmulatorCopies` in the bases."""

    ale: Any
    perception: PongPerception
    pixels: bool
    render_mode: str | None

    def _start_screen(self) -> None:
        """The buffers, before the first :meth:`_look`."""
        self._screen = np.zeros(FRAME_SHAPE[:2], np.uint8)  # palette indices: the perception's input, reused
        self._frame: np.ndarray | None = np.zeros(FRAME_SHAPE, np.uint8)  # RGB; None: this step's not grabbed

    def _look(self) -> None:
        """What the players see of the emulator's screen now: the perception reads the palette indices, and
        the RGB frame is grabbed only when pixels may be read."""
        self._read_screen(self._screen)
        self.perception.update_screen(self._screen)
        self._frame = self.ale.getScreenRGB() if self.pixels or self.render_mode == "rgb_array" else None

    def _read_screen(self, buffer: np.ndarray) -> None:
        """The emulator's palette-index screen into ``buffer``."""
        self.ale.getScreen(buffer)

    def _latest_frame(self) -> np.ndarray:
        """This step's RGB frame, grabbed now if :meth:`_look` did not: nothing has acted on the emulator
        since, so its screen is still this step's."""
        if self._frame is None:
            self._frame = self.ale.getScreenRGB()
        return self._frame

    def __getstate__(self) -> dict[str, Any]:
        """A copy's new emulator has not drawn this step's screen, so the frame goes with the copy."""
        self._latest_frame()
        return super().__getstate__()  # type: ignore[misc]
