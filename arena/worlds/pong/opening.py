"""How a Pong env plays an opening before a game's first observation (the openings themselves are the
play layer's, :mod:`tournaments.play.openings`): ``{"noop_frames": K}`` is K emulator frames in which
neither paddle moves; ``{"moves": [[right, left], ...]}`` is one agent step (``frame_skip`` frames) per
move, each paddle's stay/up/down sent as the plain moves (never FIRE, so no ball is served early)."""

from __future__ import annotations

from typing import Any

from arena.worlds.pong.actions import PLAIN_ACTIONS, STAY


def opening_frames(opening: dict[str, Any] | None, frame_skip: int) -> list[tuple[int, int]]:
    """Per emulator frame, the (right, left) indices into Pong's minimal action set."""
    if not opening:
        return []
    if "noop_frames" in opening:
        noop = int(PLAIN_ACTIONS[STAY])
        return [(noop, noop)] * int(opening["noop_frames"])
    frames: list[tuple[int, int]] = []
    for right, left in opening["moves"]:
        frames += [(int(PLAIN_ACTIONS[right]), int(PLAIN_ACTIONS[left]))] * frame_skip
    return frames
