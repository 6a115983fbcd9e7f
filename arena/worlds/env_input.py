"""What every world's env checks of the values its clients give it, as Gymnasium's own envs check them
(``Discrete.contains``, ``metadata["render_modes"]``, ALE's ``repeat_action_probability``): a bad value is a
``ValueError`` that names it, never a value played as some other one. The checks on every step are a few
comparisons.

* an **action** of a ``Discrete(n)`` space is an ``int``, a numpy integer or a 0-d integer array in
  ``[0, n)``: a float, a bool, a negative (which a tuple index would read from the end) or one past the space
  is refused;
* a **whole number** (a frame skip) is an ``int`` in its range, and a **real number** a finite one;
* ``render_mode`` is one of the env's ``metadata["render_modes"]`` or None;
* a **probability** (sticky actions) is a number in [0, 1];
* **reset options** are None or a dict, whose keys the env knows are checked.
"""

from __future__ import annotations

import math
from collections.abc import Collection
from typing import Any

import numpy as np


def discrete_action(action: Any, n: int) -> int:
    """``action`` of a ``Discrete(n)`` space, as an ``int``."""
    if action.__class__ is not int:
        if not (isinstance(action, np.integer | np.ndarray) and action.shape == () and action.dtype.kind in "iu"):
            raise ValueError(f"an action is an integer in [0, {n}), got {action!r} ({type(action).__name__})")
        action = int(action)
    if not 0 <= action < n:
        raise ValueError(f"an action is an integer in [0, {n}), got {action}")
    return action


def whole_number(value: Any, name: str, least: int = 0) -> int:
    """``value`` as the count ``name``, an ``int`` of at least ``least``."""
    if value.__class__ is not int or value < least:
        raise ValueError(f"{name} must be a whole number of at least {least}, got {value!r}")
    return value


def finite(value: Any, name: str) -> float:
    """``value`` as the real number ``name``: an ``int`` or a ``float``, neither infinite nor NaN."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def render_mode(mode: str | None, modes: Collection[str]) -> str | None:
    """``mode`` as the ``render_mode`` of an env whose ``metadata["render_modes"]`` are ``modes``."""
    if mode is not None and mode not in modes:
        raise ValueError(f"render_mode must be one of {', '.join(map(repr, modes))} or None, got {mode!r}")
    return mode


def probability(value: Any, name: str) -> float:
    """``value`` as the probability ``name``."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0.0 <= value <= 1.0:
        raise ValueError(f"{name} must be a probability in [0, 1], got {value!r}")
    return float(value)


def reset_options(options: Any) -> dict[str, Any]:
    """A reset's ``options`` (None: none). The env checks the values of the keys it knows, and other keys are
    left alone, as Gymnasium's and PettingZoo's envs leave them (PettingZoo's API test resets with
    ``{"options": 1}``)."""
    if options is None:
        return {}
    if not isinstance(options, dict):
        raise ValueError(f"reset options are a dict or None, got {type(options).__name__}")
    return options
