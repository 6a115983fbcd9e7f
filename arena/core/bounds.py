"""The most each count may be: enough for any real run, and few enough that a mistyped ``--games
1000000000000`` is refused instead of running for ever without storing a match; and the most a time limit
may be. The CLI's options, the batch file's fields and the stored configs are all checked against these
(each option's ``--help`` says its bound)."""

from __future__ import annotations

BOUNDS = {"games": 100_000, "points": 99, "max_steps": 10_000_000, "episodes": 1_000_000, "seeds": 10_000,
          "workers": 4096, "steps": 10**10, "eval_games": 10_000}  # fmt: skip


MAX_TIMEOUT_S = 7 * 24 * 3600  # a time limit (--act-timeout, --match-timeout) of more than a week is a typo


def count_problem(name: str, value: int) -> str | None:
    """What is wrong with ``value`` as the count ``name`` (below 1, or above its bound in :data:`BOUNDS`),
    as ``must be at least 1, got 0``; None when nothing is."""
    most = BOUNDS.get(name)
    if value < 1:
        return f"must be at least 1, got {value}"
    if most is not None and value > most:
        return f"must be at most {most}, got {value}"
    return None


def timeout_problem(seconds: float) -> str | None:
    """What is wrong with ``seconds`` as a time limit (0: none): negative, not a finite number, or above
    :data:`MAX_TIMEOUT_S`; None when nothing is."""
    if not 0 <= seconds <= MAX_TIMEOUT_S:
        return f"must be 0 (no limit) or a number of seconds up to {MAX_TIMEOUT_S}, got {seconds}"
    return None
