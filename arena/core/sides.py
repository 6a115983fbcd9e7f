"""The two sides of a two-player game: ``"right"`` (Pong's green paddle, and the only side of a
single-player env) and ``"left"`` (the orange paddle)."""

from __future__ import annotations

from typing import Literal

Side = Literal["right", "left"]
SIDES: tuple[Side, Side] = ("right", "left")


def other_side(side: Side) -> Side:
    """The opponent's side."""
    return "left" if side == "right" else "right"
