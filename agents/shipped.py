"""The trained players that ship with the package: one checkpoint per learning player and world in
``agents/checkpoints/``, each beside a metadata JSON of the same stem (the command that made it, its seeds,
opponents, budget, wall time, evaluation scores and the arena version). ``make checkpoints`` regenerates
them all (``scripts/make_checkpoints.py``).

A player with a ``pretrained`` parameter (``dqn``, ``ql``, ``mprl``, ``mprl-plus``) starts from its world's shipped
checkpoint when the spec names none; ``NAME@fresh`` (``pretrained=false``) is the untrained player and
``NAME@FILE`` another checkpoint (:mod:`agents.registry`).
"""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path
from typing import Any

FOLDER = "checkpoints"
# (world, player, variant) -> file in agents/checkpoints/; a variant is what a checkpoint must fit beyond
# the player's name (DQN: its input mode), "" for a tabular player
SHIPPED: dict[tuple[str, str, str], str] = {
    ("pong", "dqn", "features"): "pong_dqn_features.pt",
    ("pong", "mprl", ""): "pong_mprl.ckpt",
    ("pong", "mprl-plus", ""): "pong_mprl_plus.ckpt",
    ("pong", "ql", ""): "pong_ql.ckpt",
    ("pendulum", "dqn", "features"): "pendulum_dqn_features.pt",
    ("pendulum", "mprl", ""): "pendulum_mprl.ckpt",
    ("pendulum", "ql", ""): "pendulum_ql.ckpt",
}


def shipped_checkpoint(world: str, name: str, variant: str = "") -> Path | None:
    """The checkpoint shipped for player ``name`` (of ``variant``) in ``world``, or None if none ships."""
    file = SHIPPED.get((world, name, variant))
    return None if file is None else Path(str(resources.files("agents") / FOLDER / file))


def shipped_metadata(world: str, name: str, variant: str = "") -> dict[str, Any] | None:
    """The metadata JSON beside a shipped checkpoint (None if none ships)."""
    path = shipped_checkpoint(world, name, variant)
    return None if path is None else json.loads(path.with_suffix(".json").read_text())


def shipped() -> list[tuple[str, str, str]]:
    """Every (world, player, variant) with a shipped checkpoint."""
    return sorted(SHIPPED)
