"""How a Pong env plays an opening before a game's first observation (the openings themselves are the
play layer's, :mod:`tournaments.play.openings`): ``{"noop_steps": K}`` is K agent steps (``frame_skip``
frames each) in which neither paddle moves, and ``{"noop_frames": K}`` K emulator frames;
``{"moves": [[right, left], ...]}`` is one agent step per move, each
paddle's stay/up/down sent as the plain moves (never FIRE, so no ball is served early).

A count of frames that is not a multiple of ``frame_skip`` shifts every later observation by a fraction of
an agent step against the game's own frame cycle; the controllers are tuned on whole steps and lose to the
Atari CPU from some of those phases (docs/tournaments.md, "Why openings are whole steps"), so the
openings a book makes are whole steps, as the DQN protocol's no-op actions are.

An opening is checked before it is played (:func:`checked_opening`), whether a reset's options or a stored
game's give it: at most :data:`MAX_OPENING_STEPS` moves, and no-op counts up to four times that."""

from __future__ import annotations

from typing import Any

from arena.worlds.pong.actions import PLAIN_ACTIONS, STAY

MAX_OPENING_STEPS = 1000  # the most moves of an opening; its no-op counts go to 4 times as many
Opening = dict[str, Any]


def checked_opening(opening: object) -> Opening:
    """``opening`` if it is one a game can start from: ``{"noop_steps": K}`` or ``{"noop_frames": K}`` with K
    from 0 to 4 × :data:`MAX_OPENING_STEPS`, or ``{"moves": [[right, left], ...]}`` with at most
    :data:`MAX_OPENING_STEPS` moves, each paddle's 0, 1 or 2; a :class:`ValueError` saying what is wrong if
    not."""
    if not isinstance(opening, dict) or len(opening) != 1:
        raise ValueError(f"an opening is one of noop_steps, noop_frames or moves, got {str(opening)[:80]}")
    (key, value), most = next(iter(opening.items())), 4 * MAX_OPENING_STEPS
    if key in ("noop_steps", "noop_frames"):
        if type(value) is not int or not 0 <= value <= most:
            raise ValueError(f"{key} must be a whole number from 0 to {most}, got {str(value)[:80]}")
    elif key == "moves":
        if not isinstance(value, list) or len(value) > MAX_OPENING_STEPS:
            raise ValueError(f"moves must be a list of at most {MAX_OPENING_STEPS} [right, left] moves")
        for move in value:
            if not (isinstance(move, list) and len(move) == 2 and all(type(m) is int and 0 <= m <= 2 for m in move)):
                raise ValueError(f"a move is [right, left], each 0, 1 or 2, got {str(move)[:80]}")
    else:
        raise ValueError(f"an opening is one of noop_steps, noop_frames or moves, got {str(key)[:80]!r}")
    return opening


def opening_frames(opening: object, frame_skip: int) -> list[tuple[int, int]]:
    """Per emulator frame, the (right, left) indices into Pong's minimal action set of ``opening`` (None: the
    power-on position), checked (:func:`checked_opening`)."""
    if opening is None:
        return []
    opening = checked_opening(opening)
    noop = int(PLAIN_ACTIONS[STAY])
    if "noop_steps" in opening:
        return [(noop, noop)] * (opening["noop_steps"] * frame_skip)
    if "noop_frames" in opening:
        return [(noop, noop)] * opening["noop_frames"]
    frames: list[tuple[int, int]] = []
    for right, left in opening["moves"]:
        frames += [(int(PLAIN_ACTIONS[right]), int(PLAIN_ACTIONS[left]))] * frame_skip
    return frames
