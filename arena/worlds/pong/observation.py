"""What every Pong player observes: ``Dict(pixels=Box(210, 160, 3), features=Box(7))``, the frame as the
right-hand player sees it (the left player's is mirrored with the paddle colours swapped) and the paper's
perception features (:mod:`arena.worlds.pong.perception`) in the same egocentric frame."""

from __future__ import annotations

import cv2
import numpy as np
from gymnasium import spaces

from arena.core.sides import Side
from arena.worlds.pong.perception import CROP_TOP, FEATURES_HIGH, FEATURES_LOW

FRAME_SHAPE = (210, 160, 3)
PADDLE_RGB: dict[Side, np.ndarray] = {
    "right": np.array([92, 186, 92], np.uint8),
    "left": np.array([213, 130, 74], np.uint8),
}
# Where the egocentric mirror must swap colours: the score line and the two paddle column bands.
_COLOUR_REGIONS = (np.s_[:CROP_TOP], np.s_[CROP_TOP:, 16:20], np.s_[CROP_TOP:, 140:144])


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
