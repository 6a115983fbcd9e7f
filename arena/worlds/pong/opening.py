"""How a Pong env plays an opening before a game's first observation (the openings themselves are the
play layer's, :mod:`tournaments.play.openings`): ``{"noop_steps": K}`` is K agent steps (``frame_skip``
frames each) in which neither paddle moves, and ``{"noop_frames": K}`` K emulator frames;
``{"moves": [[right, left], ...]}`` is one agent step per move, each
paddle's stay/up/down sent as the plain moves (never FIRE, so no ball is served early).

A count of frames that is not a multiple of ``frame_skip`` shifts every later observation by a fraction of
an agent step against the game's own frame cycle; the controllers are tuned on whole steps and lose to the
Atari CPU from some of those phases (docs/tournaments.md, "Why openings are whole steps"), so the
openings a book makes are whole steps, as the DQN protocol's no-op actions are."""

from __future__ import annotations

from typing import Any

from arena.worlds.pong.actions import PLAIN_ACTIONS, STAY


def opening_frames(opening: dict[str, Any] | None, frame_skip: int) -> list[tuple[int, int]]:
    """Per emulator frame, the (right, left) indices into Pong's minimal action set."""
    if not opening:
        return []
    noop = int(PLAIN_ACTIONS[STAY])
    if "noop_steps" in opening:
        return [(noop, noop)] * (int(opening["noop_steps"]) * frame_skip)
    if "noop_frames" in opening:
        return [(noop, noop)] * int(opening["noop_frames"])
    frames: list[tuple[int, int]] = []
    for right, left in opening["moves"]:
        frames += [(int(PLAIN_ACTIONS[right]), int(PLAIN_ACTIONS[left]))] * frame_skip
    return frames
