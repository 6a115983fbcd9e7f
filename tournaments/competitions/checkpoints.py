"""A learner's checkpoint as bytes, for the results store: written with the agent's own ``save`` and read
back with its own ``load``, through a private temporary file (every format a player has is a file)."""

from __future__ import annotations

import tempfile
from pathlib import Path

from agents.base import Agent

_NAME = "agent.ckpt"


def checkpoint_bytes(agent: Agent) -> bytes:
    """What ``agent.save`` writes, as bytes."""
    with tempfile.TemporaryDirectory(prefix="arena-checkpoint-") as folder:
        path = Path(folder) / _NAME
        agent.save(path)
        return path.read_bytes()


def restore_checkpoint(agent: Agent, data: bytes) -> None:
    """Load bytes of :func:`checkpoint_bytes` into ``agent`` with its ``load``."""
    with tempfile.TemporaryDirectory(prefix="arena-checkpoint-") as folder:
        path = Path(folder) / _NAME
        path.write_bytes(data)
        agent.load(path)
