"""Players as values: a spec string is resolved once, where it comes in (a command's argument, a batch file, a
stored config read back), into the :data:`Entrant` it names, and everything below takes the value.

An entrant is a registered :class:`Player` (its canonical spec, the checkpoint file it loads as an absolute
path, and that file's digest) or the :data:`ATARI_CPU`, the emulator's own opponent, which has no agent to
build. :func:`resolve` checks a spec with one strength everywhere: the grammar, the name in its world, every
parameter, and the checkpoint, which must be a regular file that the player loads (the player is built once);
whatever is wrong is one :class:`~arena.core.errors.UserError` naming the spec.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace
from pathlib import Path

from agents import registry
from agents.base import Agent, CheckpointError
from agents.spec import FRESH, parse_spec

CPU = "cpu"  # the name of the Atari CPU's spec


@dataclass(frozen=True)
class Player:
    """A registered player of ``world``: ``spec`` in its canonical spelling, with its checkpoint path as given;
    ``checkpoint`` the file it loads (absolute: its spec's, or the shipped one; None: none) and ``digest`` the
    first 16 hex digits of that file's SHA-256 (``""`` for none)."""

    spec: str
    world: str
    checkpoint: Path | None
    digest: str

    @property
    def name(self) -> str:
        return parse_spec(self.spec).name

    def create(self) -> Agent:
        """A new agent of this player, its checkpoint loaded from :attr:`checkpoint`."""
        parsed = parse_spec(self.spec)
        if parsed.checkpoint is not None and parsed.checkpoint != FRESH:
            assert self.checkpoint is not None
            parsed = replace(parsed, checkpoint=str(self.checkpoint))
        return registry.create(parsed, self.world)


@dataclass(frozen=True)
class AtariCPU:
    """The Atari's built-in opponent: the emulator plays it, always on the left paddle of Pong."""

    spec: str = CPU
    world: str = "pong"
    checkpoint: None = None
    digest: str = ""

    @property
    def name(self) -> str:
        return CPU


ATARI_CPU = AtariCPU()
Entrant = Player | AtariCPU


def is_cpu(spec: str) -> bool:
    """Whether a spec names the Atari's built-in opponent (for specs a stored config holds as text)."""
    return parse_spec(spec).name == CPU


def resolve(spec: str, world: str = "pong", folder: Path | None = None) -> Entrant:
    """The entrant ``spec`` names in ``world``, checked (this module's docstring); a checkpoint path in it is
    named from ``folder`` (a results file's, for a stored spec; by default the working folder)."""
    canonical = registry.canonical(spec, world)
    parsed = parse_spec(canonical)
    if world == "pong" and parsed.name == CPU:
        return ATARI_CPU
    path, digest = checkpoint_of(canonical, world, folder)
    registry.create(
        parsed if path is None or parsed.checkpoint is None else replace(parsed, checkpoint=str(path)), world
    )
    return Player(canonical, world, path, digest)


def checkpoint_of(spec: str, world: str = "pong", folder: Path | None = None) -> tuple[Path | None, str]:
    """The checkpoint file the player ``spec`` names loads (absolute; its spec's, named from ``folder``, or the
    shipped one) and its digest; ``(None, "")`` for a player that loads none. A file that is missing, or a
    folder in its place, is a :class:`~agents.base.CheckpointError`; the player is not built."""
    parsed = parse_spec(spec)
    if parsed.checkpoint is not None and parsed.checkpoint != FRESH and folder is not None:
        parsed = replace(parsed, checkpoint=str(folder / parsed.checkpoint))
    path = registry.checkpoint_file(parsed, world)
    if path is None:
        return None, ""
    path = path.absolute()
    if not path.is_file():
        what = "is not a file" if path.exists() else "does not exist"
        raise CheckpointError(f"the checkpoint of {spec} {what}: {path}")
    return path, hashlib.sha256(path.read_bytes()).hexdigest()[:16]
