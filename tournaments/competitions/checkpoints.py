"""A learner's checkpoint as bytes, for the results store: written with the agent's own ``save`` and read
back with its own ``load``, through a private temporary file (every format a player has is a file); and
a run's config as its results file stores it (:func:`in_results_file`), which means its players: their
checkpoint paths relative to the file and the digest of each checkpoint file a player loads."""

from __future__ import annotations

import tempfile
import warnings
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path

from agents.base import Agent, CheckpointError
from agents.entrants import checkpoint_of
from agents.spec import checkpoint_from, checkpoint_relative_to, split_specs
from tournaments.results.store import Config, StoredRun

_NAME = "agent.ckpt"


def checkpoint_bytes(agent: Agent) -> bytes:
    """What ``agent.save`` writes, as bytes."""
    with tempfile.TemporaryDirectory(prefix="arena-checkpoint-") as folder:
        path = Path(folder) / _NAME
        agent.save(path)
        return path.read_bytes()


def restore_checkpoint(agent: Agent, data: bytes, source: str = "the stored checkpoint") -> None:
    """Load bytes of :func:`checkpoint_bytes` into ``agent`` with its ``load``. Bytes that do not load raise
    :class:`~agents.base.CheckpointError` naming ``source``, where they were kept (a results file's
    checkpoint of a player), not the private file they were read from."""
    with tempfile.TemporaryDirectory(prefix="arena-checkpoint-") as folder:
        path = Path(folder) / _NAME
        path.write_bytes(data)
        try:
            agent.load(path)
        except CheckpointError as error:
            raise CheckpointError(str(error).replace(str(path), source)) from error


def checkpoint_digest(spec: str, world: str = "pong") -> str:
    """The digest of the checkpoint file the player ``spec`` of ``world`` loads (:func:`~agents.entrants.checkpoint_of`:
    a missing file is one line), or ``""`` for a player that loads none."""
    return checkpoint_of(spec, world)[1]


def in_results_file(config: Config, db: Path) -> Config:
    """``config`` as the results file ``db`` stores it: its players' checkpoint paths (its ``SPECS`` fields),
    named from the working folder, written relative to the file's folder (so the same command resumes it
    from any folder, and ``arena replay`` finds the checkpoints from any folder), and the content digest of
    the checkpoint file each player loads (:func:`checkpoint_digest`), so that a checkpoint that changed
    since (a player retrained in place, another shipped checkpoint) is another run."""
    digests = tuple(checkpoint_digest(loaded, config.WORLD) for loaded in config.loads().values())
    return replace(
        _with_specs(config, lambda spec: checkpoint_relative_to(spec, db.parent)),
        checkpoints=digests if any(digests) else None,
    )


def from_results_file(config: Config, db: Path) -> Config:
    """A config of :func:`in_results_file` as a command gives it: its checkpoint paths named from the
    working folder, without digests (:func:`in_results_file` takes them again)."""
    return replace(_with_specs(config, lambda spec: checkpoint_from(spec, db.parent)), checkpoints=None)


def _with_specs(config: Config, rewritten: Callable[[str], str]) -> Config:
    """``config`` with every spec of its ``SPECS`` fields ``rewritten`` (a pool's each, joined by commas)."""
    fields: dict[str, object] = {}
    for name in config.SPECS:
        value = getattr(config, name)
        if isinstance(value, str):
            fields[name] = ",".join(rewritten(spec) for spec in split_specs(value))
        elif value is not None:
            fields[name] = tuple(rewritten(spec) for spec in value)
    return replace(config, **fields)


def changed_checkpoints(before: Config, config: Config) -> str | None:
    """The players (joined by commas) whose checkpoint content changed from ``before`` to ``config``, where
    they are one run but for those contents; None where they are the same run, or differ otherwise."""
    if before.digest() == config.digest():
        return None
    if replace(before, checkpoints=None).digest() != replace(config, checkpoints=None).digest():
        return None
    then, now = before.checkpoint_of, config.checkpoint_of
    return ", ".join(spec for spec in config.specs if then.get(spec) != now[spec])


def warn_of_changed_checkpoints(stored: Sequence[StoredRun[Config]], config: Config) -> None:
    """One warning when ``stored`` (the runs of ``config``'s kind a results file holds) has no run of
    ``config`` but one that is ``config`` but for the content of its players' checkpoints: ``config`` is
    another run, and says why."""
    for run in reversed(stored):
        if run.config_hash == config.digest():
            return
        changed = changed_checkpoints(run.config, config)
        if changed is not None:
            warnings.warn(
                f"the checkpoint of {changed} changed since {run.kind} {run.id} was played: "
                f"this is another {run.kind} beside it",
                stacklevel=3,
            )
            return
