"""Openings: every game of a match starts from its own seeded, reproducible position, and both sides of a
pairing play each opening (a *game pair*, as cutechess and fastchess play an opening with colours
swapped), so that repeated games are different games and a side's advantage cancels within a pair.

Pong on the ALE is deterministic (frame skip 4, no sticky actions) and so are most players, so without
openings repeated games are replays of one game. An :class:`OpeningBook` offers:

* ``noop[:K]`` — the Atari evaluation protocol's no-op starts (Mnih et al. 2015): 0 to K (30) no-op
  actions (agent steps, 4 frames each) for both paddles before the players take over, the counts of a
  match's games a seeded permutation of 0..K, so that its first K + 1 games all start differently (the
  serve's timing, and so the ball's flight, moves with the count). Whole steps, not single frames: a
  fraction of a step shifts the phase every later observation is taken at, and the controllers lose to
  the CPU from some phases (:mod:`arena.worlds.pong.opening`);
* ``random[:K]`` — K (8) seeded random moves (stay/up/down) of both paddles, one agent step each;
* ``none`` — the paper's protocol (PongDeterministic): every game from the power-on position;

and, independently, **sticky actions** (``sticky`` = ALE's ``repeat_action_probability``, 0.25 in Machado
et al. 2018, "Revisiting the ALE"): on every frame the emulator repeats the previous action with that
probability, seeded with the game.

An opening is a small JSON-able dict (``{"noop_steps": 17}`` or ``{"moves": [[1, 2], ...]}``) the env
applies on reset (``options={"opening": ...}``) before its first observation; it is stored with the game,
so a stored game can be replayed from its opening exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from arena.core.errors import UserError
from arena.worlds.pong.opening import MAX_OPENING_STEPS, Opening

KINDS = {"none": 0, "noop": 30, "random": 8}  # each kind's default size
PAPER = "none"  # arena train and arena experiment: the paper's protocol
TOURNAMENT = "noop:30"  # arena tournament and arena play: distinct games by default


class OpeningError(UserError, ValueError):
    """An openings option that names no opening kind, or a sticky probability outside [0, 1)."""


@dataclass(frozen=True)
class OpeningBook:
    """Where games start: ``kind`` (none, noop, random) of ``size``, with sticky actions ``sticky``."""

    kind: str = PAPER
    size: int = 0
    sticky: float = 0.0

    @classmethod
    def parse(cls, text: str, sticky: float = 0.0) -> OpeningBook:
        """``none``, ``noop``, ``noop:K``, ``random`` or ``random:K``."""
        kind, _, size = text.strip().partition(":")
        if kind not in KINDS:
            raise OpeningError(f"--openings must be one of none, noop[:K], random[:K]; got {text!r}")
        try:
            count = int(size) if size else KINDS[kind]
        except ValueError:
            raise OpeningError(f"--openings {kind}:K needs a whole number K, got {size!r}") from None
        if kind != "none" and not 1 <= count <= MAX_OPENING_STEPS:
            raise OpeningError(f"--openings {kind}:K needs K in [1, {MAX_OPENING_STEPS}], got {count}")
        if not (math.isfinite(sticky) and 0 <= sticky < 1):
            raise OpeningError(f"--sticky must be a probability in [0, 1), got {sticky}")
        return cls(kind, 0 if kind == "none" else count, sticky)

    def __str__(self) -> str:
        return self.kind if self.kind == "none" else f"{self.kind}:{self.size}"

    def opening(self, seed: int, index: int) -> Opening | None:
        """The opening of game ``index`` of a match whose openings are seeded with ``seed`` (None: the
        power-on position)."""
        if self.kind == "none":
            return None
        if self.kind == "noop":
            counts = np.random.default_rng(seed).permutation(self.size + 1)
            return {"noop_steps": int(counts[index % len(counts)])}
        return {"moves": np.random.default_rng([seed, index]).integers(0, 3, size=(self.size, 2)).tolist()}
