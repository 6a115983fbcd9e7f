"""The agent interface every player implements, whatever the world, and the task a player plays through.

An agent sees one observation per step and answers one action (for Pong an int of
:data:`arena.worlds.pong.actions.ACTION_NAMES`, for the pendulum an index of the env's ``levels``, speeds
or forces). Learning agents also get every transition through :meth:`Agent.learn`; frozen agents
(``training = False``) are never shown one. ``save``/``load`` persist whatever the agent has learned; an
agent without learned state saves its spec so that a file always says what it holds.

An algorithm that plays several worlds is one :class:`TaskPlayer`: the algorithm lives in the player,
everything world-specific (Q-L's state, MPRL's handover, the MPC's model, DQN's input) in a
:class:`Task`, one per world, chosen by the world it plays in (:attr:`TaskPlayer.tasks`).
"""

from __future__ import annotations

import json
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from arena.core.errors import UserError
from arena.core.files import parse_json, write_text

AGENT_FORMAT, AGENT_VERSION = "mprl-arena-agent", 1  # the JSON checkpoint of Agent.save


class CheckpointError(UserError, ValueError):
    """A checkpoint file is missing, corrupt or made for another agent or configuration."""


class DivergenceError(UserError, ArithmeticError):
    """A learner's update that would make a learned value (a Q-value, a network's weight or its gradient) NaN
    or infinite: refused at that update, before the value is written, so that no checkpoint ever holds it."""


@dataclass(frozen=True, slots=True)
class Transition:
    """One step as a learner sees it: s, a, r, s' and whether the episode ended there."""

    observation: Any
    action: int
    reward: float
    next_observation: Any
    terminated: bool
    truncated: bool


class Agent(ABC):
    """A player. Subclasses set :attr:`name` (and :attr:`worlds`) and implement :meth:`act`."""

    name: ClassVar[str]
    worlds: ClassVar[tuple[str, ...]] = ("pong",)  # the worlds it plays (arena.worlds.WORLDS)
    learns: ClassVar[bool] = False  # whether learn() changes anything
    takes_checkpoint: ClassVar[bool] = True  # whether NAME@FILE means anything (not for the emulator's CPU)
    # what `arena train` learns over when no budget is given (episodes or steps, and eval_every in env steps)
    training_defaults: ClassVar[dict[str, int]] = {"episodes": 50}
    pretrained: bool = False  # starts from its shipped checkpoint (agents.shipped); a `pretrained` parameter sets it
    # Whether it reads an observation's pixels: the game loop makes a Pong env whose players all read only the
    # features without them (it then never grabs the RGB frame, the largest cost of its step). True unless
    # a player says otherwise, so that a plugin that reads them always gets them.
    reads_pixels: bool = True

    def __init__(self) -> None:
        self.training = self.learns

    def reset(self, seed: int | None = None) -> None:
        """Called at the start of every game (episode); ``seed`` makes any randomness reproducible."""

    @abstractmethod
    def act(self, observation: Any) -> int:
        """The action for this observation."""

    def learn(self, transition: Transition) -> None:
        """Called after every step while :attr:`training` is true (a no-op for agents that do not learn)."""

    def stats(self) -> dict[str, float]:
        """Per-game statistics to report (e.g. MPRL's share of MPC steps); reset by :meth:`reset`."""
        return {}

    @property
    def checkpoint_variant(self) -> str:
        """What a shipped checkpoint must fit beyond the player's name (:mod:`agents.shipped`); none here."""
        return ""

    def state_dict(self) -> dict[str, Any]:
        """JSON-serialisable learned state; agents with large state override :meth:`save`/:meth:`load`."""
        return {}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Inverse of :meth:`state_dict`."""

    def save(self, path: str | Path) -> None:
        """Write a checkpoint: the agent's name and its :meth:`state_dict`, as JSON, atomically (a kill
        mid-save leaves the previous checkpoint, never a truncated one)."""
        payload = {"format": AGENT_FORMAT, "version": AGENT_VERSION, "agent": self.name, "state": self.state_dict()}
        write_text(path, json.dumps(payload))

    def load(self, path: str | Path) -> None:
        """Read a checkpoint written by :meth:`save`; raises :class:`CheckpointError` if it does not fit."""
        try:
            payload = parse_json(Path(path).read_text())
        except (OSError, ValueError) as error:  # ValueError: not UTF-8, not JSON, or nested too deeply
            raise CheckpointError(f"cannot read checkpoint {path}: {error}") from error
        if not isinstance(payload, dict) or payload.get("format") != AGENT_FORMAT:
            raise CheckpointError(f"{path} is not an MPRL Arena agent checkpoint")
        if payload.get("version") != AGENT_VERSION:
            raise CheckpointError(f"{path} has agent checkpoint version {payload.get('version')!r}, expected 1")
        if payload.get("agent") != self.name:
            raise CheckpointError(f"{path} holds a {payload.get('agent')!r} agent, not {self.name!r}")
        state = payload.get("state", {})
        if not isinstance(state, dict):
            raise CheckpointError(f"{path} is corrupt: its state is a {type(state).__name__}, not an object")
        try:
            self.load_state_dict(state)
        except (KeyError, TypeError, ValueError) as error:  # a state of the right shape, wrong content
            raise CheckpointError(f"{path} does not fit a {self.name} agent: {error}") from error

    def start_from(self, path: str | Path) -> None:
        """Load a checkpoint as where this agent starts (a spec's ``NAME@FILE``), not as a stopped run to
        go on with: :meth:`load`, unless the agent's learning has a schedule of its own to start (DQN's ε)."""
        self.load(path)


class Task:
    """The world-specific part of a :class:`TaskPlayer`: what its algorithm needs to know about one world.

    Its ``__init__`` keyword arguments are the player's world-specific spec parameters (e.g. Pong
    MPRL's ``h_y``); the first line of its docstring completes the player's summary in ``arena agents``.
    """

    world: ClassVar[str]

    def reset(self) -> None:
        """Called at the start of every game (episode), from the player's :meth:`Agent.reset`."""

    def stats(self) -> dict[str, float]:
        """Per-game statistics of the task's own machinery (e.g. the MPC's solves)."""
        return {}

    @property
    def checkpoint_variant(self) -> str:
        """What a shipped checkpoint must fit beyond the player's name and the world (:mod:`agents.shipped`):
        nothing here; a pendulum task on the authors' actuator says so."""
        return ""


class TaskPlayer(Agent):
    """One algorithm in every world it has a :class:`Task` for; its worlds are the keys of :attr:`tasks`.

    Its constructor takes the task first, then the algorithm's parameters. :attr:`world_defaults`
    holds the defaults that differ between worlds (they replace the constructor's or the task's for
    that world), declared once here and shown by ``arena agents``.
    """

    tasks: ClassVar[dict[str, type[Task]]]
    world_defaults: ClassVar[dict[str, dict[str, Any]]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        if "tasks" in cls.__dict__:
            cls.worlds = tuple(cls.tasks)

    def __init__(self, task: Task) -> None:
        super().__init__()
        self.task = task

    def reset(self, seed: int | None = None) -> None:
        self.task.reset()

    def stats(self) -> dict[str, float]:
        return self.task.stats()

    @property
    def checkpoint_variant(self) -> str:
        return self.task.checkpoint_variant
