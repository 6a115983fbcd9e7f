"""A learner's checkpoint as bytes, for the results store: written with the agent's own ``save`` and read
back with its own ``load``, through a private temporary file (every format a player has is a file); and
the digest of the checkpoint file a player loads, which a stored tournament keeps to know its players."""

from __future__ import annotations

import hashlib
import tempfile
from pathlib import Path

from agents import registry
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


def checkpoint_digest(spec: str) -> str:
    """The SHA-256 (its first 16 hex digits) of the checkpoint file the Pong player ``spec`` loads
    (:func:`agents.registry.checkpoint_file`), or ``""`` for a player that loads none."""
    path = registry.checkpoint_file(spec)
    return "" if path is None else hashlib.sha256(path.read_bytes()).hexdigest()[:16]
