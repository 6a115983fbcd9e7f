"""The one exception type the CLI turns into a one-line message and exit code 2, and what keeps its
messages one line whatever they quote (:func:`shortened`, :func:`listed`, :func:`overflowed`).

Anything a user can get wrong (a spec, a player name, a checkpoint, a path, a config) raises a
subclass of :class:`UserError`; every other exception is a bug and keeps its traceback.
"""

from __future__ import annotations

import math


class UserError(Exception):
    """Bad input from the user: the message says what is wrong and, where it can, what would be right."""


def shortened(text: str, most: int = 80) -> str:
    """``text`` as a message shows it: whole if it is at most ``most`` characters, else its ends and its
    length (``1111…1111 (100000 characters)``), so that no value makes a message longer than a line."""
    if len(text) <= most:
        return text
    end = most // 2
    return f"{text[:end]}…{text[-end:]} ({len(text)} characters)"


def listed(items: list[str], most: int = 10) -> str:
    """``items`` joined by commas, all of them if there are at most ``most``, else the first and the last
    few and how many there are (``1, 2, 3, 4, 5, …, 9998, 9999, 10000 (10000 in all)``)."""
    if len(items) <= most:
        return ", ".join(items)
    end = most // 2
    return f"{', '.join(items[:end])}, …, {', '.join(items[-end:])} ({len(items)} in all)"


def overflowed(text: str, number: float) -> bool:
    """Whether ``number``, read from ``text``, is infinite only because the numeral is too large for a float
    (``1e999``, a hundred thousand digits), not because ``text`` says ``inf``."""
    return number in (math.inf, -math.inf) and text.strip().lstrip("+-").lower() not in ("inf", "infinity")
