"""DQN checkpoint files: Q-network weights with the config they fit, and the checkpoints that ship.

A checkpoint is a ``torch.save`` dict ``{"format": "mprl-arena-dqn", "version": 1, "arena_version",
"config", "steps", "schedule_from", "q_network"}``: ``steps`` the env steps it learned from,
``schedule_from`` the step count its ε schedule started at (absent: ``steps``); ``config`` is what a
player must match to load the weights: ``{"mode", "hidden", "history", "world"}`` (a checkpoint without
``world`` holds a Pong network). ``q_network`` holds the Q-network's weights under the keys of a TorchRL
:class:`~torchrl.modules.QValueActor`'s state dict: the network's own keys after ``WEIGHTS_PREFIX``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import torch

from agents.base import CheckpointError
from arena import __version__
from arena.core.files import atomic_writer

CHECKPOINT_FORMAT = "mprl-arena-dqn"
CHECKPOINT_VERSION = 1
WEIGHTS_PREFIX = "module.0.module."  # where a QValueActor's state dict holds its network's


def describe(config: object) -> str:
    """A config as spec-like text: ``mode=features, hidden=128, history=2``."""
    if not isinstance(config, dict):
        return "?"
    return ", ".join(f"{key}={value}" for key, value in config.items())


def save_checkpoint(
    path: str | Path, config: dict[str, Any], q_network: dict[str, Any], steps: int, schedule_from: int
) -> None:
    """Write Q-network weights (the network's state dict) with their config and the version, atomically
    (a kill mid-save leaves the previous checkpoint, never a truncated one)."""
    payload = {
        "format": CHECKPOINT_FORMAT,
        "version": CHECKPOINT_VERSION,
        "arena_version": __version__,
        "config": config,
        "steps": steps,
        "schedule_from": schedule_from,
        "q_network": {WEIGHTS_PREFIX + key: value.detach().cpu() for key, value in q_network.items()},
    }
    with atomic_writer(path) as file:
        torch.save(payload, file)


def read_checkpoint(path: str | Path) -> dict[str, Any]:
    """The payload of a checkpoint written by :func:`save_checkpoint`, read onto the CPU (a learner copies
    the weights to its device), its config's world filled in and its weights under the network's own keys;
    :class:`CheckpointError` if the file is missing, corrupt or of another format or version."""
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError as error:
        raise CheckpointError(f"dqn checkpoint {path} does not exist") from error
    except Exception as error:  # torch raises many kinds (pickle, zip, runtime) for a bad file
        raise CheckpointError(f"cannot read dqn checkpoint {path}: corrupt or not a torch checkpoint") from error
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path} is not a dqn checkpoint")
    if payload.get("version") != CHECKPOINT_VERSION:
        raise CheckpointError(
            f"{path} has dqn checkpoint version {payload.get('version')}, expected {CHECKPOINT_VERSION}"
        )
    _check_contents(path, payload)
    payload["config"] = {"world": "pong"} | payload["config"]
    payload["q_network"] = {key.removeprefix(WEIGHTS_PREFIX): value for key, value in payload["q_network"].items()}
    return payload


def _check_contents(path: str | Path, payload: dict[str, Any]) -> None:
    """Refuse a payload of the right format whose parts are not what :func:`save_checkpoint` writes
    (:class:`CheckpointError`): weights that are not dense CPU tensors (sparse ones, or tensors on the
    ``meta`` device, which hold no data) or not finite, a step count that is not one, so that a forged or
    damaged file fails when it is opened."""
    config, weights, steps = payload.get("config"), payload.get("q_network"), payload.setdefault("steps", 0)
    if not isinstance(config, dict) or not all(isinstance(key, str) for key in config):
        raise CheckpointError(f"{path} is corrupt: its config is not a dict")
    if not isinstance(weights, dict) or not weights:
        raise CheckpointError(f"{path} is corrupt: its q_network is a {type(weights).__name__}, not a state dict")
    for key, value in weights.items():
        if not isinstance(key, str) or not isinstance(value, torch.Tensor):
            raise CheckpointError(f"{path} is corrupt: q_network entry {key!r} is not a tensor")
        if value.layout != torch.strided or value.device.type != "cpu":  # what save_checkpoint writes
            raise CheckpointError(
                f"{path} is corrupt: q_network entry {key!r} is a {value.layout} tensor on the {value.device.type} "
                "device, not a dense tensor on the CPU"
            )
        if value.is_floating_point() and not bool(torch.isfinite(value).all()):
            raise CheckpointError(f"{path} is corrupt: q_network entry {key!r} holds NaN or infinite weights")
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 0:
        raise CheckpointError(f"{path} is corrupt: steps={steps!r} is not a non-negative int")
    schedule_from = payload.setdefault("schedule_from", steps)
    if isinstance(schedule_from, bool) or not isinstance(schedule_from, int) or not 0 <= schedule_from <= steps:
        raise CheckpointError(f"{path} is corrupt: schedule_from={schedule_from!r} is not a step count up to {steps}")
