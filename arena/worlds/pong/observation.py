"""What a Pong player observes, as ALE's ``obs_type`` names it (:data:`OBS_TYPES`), always egocentric: the
frame as the right-hand player sees it (the left player's is mirrored with the paddle colours swapped) and
the paper's perception features (:mod:`arena.worlds.pong.perception`) in the same frame.

* ``"rgb"``: the frame, ``Box(0, 255, (210, 160, 3), uint8)``, what Gymnasium's and SuperSuit's image
  wrappers take;
* ``"grayscale"``: the frame in the ALE's grayscale (``ale.getScreenGrayscale``), ``Box(0, 255, (210, 160),
  uint8)``;
* ``"features"``: the seven features, ``Box(7)`` float32, what an MLP policy takes;
* ``"dict"``: ``Dict(pixels=Box(210, 160, 3), features=Box(7))``, what the arena's own players read.

The left player's mirrored frame costs about as much as the whole perception, and most players read only
the features, so in a dict it is built when first read (:class:`LazyPixels`). Grabbing the RGB frame at all
costs more than the rest of the arena's step, so an env of dicts made with ``pixels=False`` (what the game
loop makes when no player reads pixels: :attr:`agents.base.Agent.reads_pixels`) never grabs it, and its
observations hold the features only (:class:`FeaturesOnly`, whose pixels raise :class:`PixelsOffError`);
neither does an env of ``"features"``."""

from __future__ import annotations

from collections.abc import ItemsView, Iterator, ValuesView
from typing import Any

import cv2
import numpy as np
from gymnasium import spaces

from arena.core.errors import UserError
from arena.core.sides import Side
from arena.worlds.pong.perception import CROP_TOP, FEATURES_HIGH, FEATURES_LOW

FRAME_SHAPE = (210, 160, 3)
PADDLE_RGB: dict[Side, np.ndarray] = {
    "right": np.array([92, 186, 92], np.uint8),
    "left": np.array([213, 130, 74], np.uint8),
}
# Where the egocentric mirror must swap colours: the score line and the two paddle column bands.
_COLOUR_REGIONS = (np.s_[:CROP_TOP], np.s_[CROP_TOP:, 16:20], np.s_[CROP_TOP:, 140:144])


OBS_TYPES = ("rgb", "grayscale", "features", "dict")
FRAME_TYPES = ("rgb", "grayscale")  # the observation types that are the frame
Observation = np.ndarray | dict[str, np.ndarray]


def holds_frame(obs_type: str, pixels: bool) -> bool:
    """Whether observations of ``obs_type`` hold the frame (a dict's, with ``pixels``); raises
    :class:`ValueError` for an unknown type, or a frame type without ``pixels``."""
    if obs_type not in OBS_TYPES:
        raise ValueError(f"obs_type must be one of {', '.join(OBS_TYPES)}, got {obs_type!r}")
    if obs_type in FRAME_TYPES and not pixels:
        raise ValueError(f"obs_type={obs_type!r} is the frame: pixels=False only goes with 'dict'")
    return obs_type in FRAME_TYPES or (obs_type == "dict" and pixels)


def observation_space(obs_type: str, pixels: bool = True) -> spaces.Space:
    """The observation space of every player of a Pong env of ``obs_type`` (a dict without ``pixels``: the
    features alone, what an env made with ``pixels=False`` observes)."""
    frame = spaces.Box(0, 255, FRAME_SHAPE, dtype=np.uint8)
    features = spaces.Box(FEATURES_LOW, FEATURES_HIGH, dtype=np.float32)
    if obs_type == "rgb":
        return frame
    if obs_type == "grayscale":
        return spaces.Box(0, 255, FRAME_SHAPE[:2], dtype=np.uint8)
    if obs_type == "features":
        return features
    return spaces.Dict({"pixels": frame, "features": features} if pixels else {"features": features})


def observation(obs_type: str, features: np.ndarray, frame: np.ndarray | None, side: Side) -> Observation:
    """``side``'s observation of ``obs_type`` from its features and the emulator's RGB frame of the court it
    saw, unmirrored (None where the observation holds no frame: :func:`holds_frame`)."""
    if obs_type == "features":
        return features
    if frame is None:
        return FeaturesOnly(features=features)
    if obs_type == "dict":
        return {"pixels": frame, "features": features} if side == "right" else LazyPixels(features, frame, side)
    own = egocentric_frame(frame, side)
    return own if obs_type == "rgb" else cv2.cvtColor(own, cv2.COLOR_RGB2GRAY)


PIXELS_OFF = (
    "this Pong env was made with pixels=False, so its observations hold the features only: make it with "
    "pixels=True (a player that reads pixels declares reads_pixels = True, and the game loop then makes its "
    "env with them)"
)


class PixelsOffError(UserError, KeyError):
    """The pixels of an observation of a Pong env made with ``pixels=False`` were read."""

    def __str__(self) -> str:
        return str(self.args[0])  # KeyError's would quote the message


class FeaturesOnly(dict[str, np.ndarray]):
    """An observation without pixels, ``{"features": ...}``: reading its ``"pixels"`` (indexing or ``get``)
    raises :class:`PixelsOffError`, never gives a frame that is not this step's."""

    __slots__ = ()

    def __missing__(self, key: str) -> np.ndarray:
        if key == "pixels":
            raise PixelsOffError(PIXELS_OFF)
        raise KeyError(key)

    def get(self, key: str, default: Any = None) -> Any:
        return self[key] if key == "pixels" else dict.get(self, key, default)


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


_UNBUILT: Any = object()  # the stored "pixels" of a LazyPixels until they are first read


class LazyPixels(dict[str, np.ndarray]):
    """An observation ``{"pixels": egocentric_frame(frame, side), "features": ...}`` whose pixels are built
    on first read and kept.

    A real ``dict`` (Gymnasium's ``Dict.contains`` and PettingZoo's checks ask for one) holding a placeholder
    until then: every way of reading a value (indexing, ``get``, ``values``, ``items``, copying, pickling,
    comparing, ``dict(observation)`` and ``**observation``) builds the pixels first, so a reader can never
    tell it from the plain dict it stands for, provided ``frame`` is never written to (the arena makes it
    read-only)."""

    __slots__ = ("_frame", "_side")

    def __init__(self, features: np.ndarray, frame: np.ndarray, side: Side) -> None:
        dict.__init__(self, pixels=_UNBUILT, features=features)
        self._frame, self._side = frame, side

    def _built(self) -> LazyPixels:
        if dict.get(self, "pixels") is _UNBUILT:
            dict.__setitem__(self, "pixels", egocentric_frame(self._frame, self._side))
        return self

    def __getitem__(self, key: str) -> np.ndarray:
        value = dict.__getitem__(self, key)
        return dict.__getitem__(self._built(), key) if value is _UNBUILT else value

    def __iter__(self) -> Iterator[str]:
        # Defined in Python so that CPython's dict merging (dict(x), {**x}, f(**x), update) reads the values
        # through __getitem__ rather than straight from the table, where the placeholder is.
        return dict.__iter__(self)

    def get(self, key: str, default: Any = None) -> Any:
        return dict.get(self._built(), key, default)

    def values(self) -> ValuesView[np.ndarray]:
        return dict.values(self._built())

    def items(self) -> ItemsView[str, np.ndarray]:
        return dict.items(self._built())

    def pop(self, *args: Any) -> Any:
        return dict.pop(self._built(), *args)

    def popitem(self) -> tuple[str, np.ndarray]:
        return dict.popitem(self._built())

    def setdefault(self, key: str, default: Any = None) -> Any:
        return dict.setdefault(self._built(), key, default)

    def copy(self) -> dict[str, np.ndarray]:
        return dict.copy(self._built())

    def __or__(self, other: Any) -> Any:
        return dict.__or__(self._built(), other)

    def __eq__(self, other: object) -> bool:
        return dict.__eq__(self._built(), other._built() if isinstance(other, LazyPixels) else other)

    def __ne__(self, other: object) -> bool:
        return not self == other

    def __repr__(self) -> str:
        return dict.__repr__(self._built())

    def __reduce__(self) -> tuple[type, tuple[dict[str, np.ndarray]]]:
        """Pickled and deep-copied as the plain dict it stands for."""
        return dict, (self.copy(),)
