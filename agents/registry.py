"""Which players exist, for which world, and how a spec string becomes an :class:`~agents.base.Agent`.

Names follow one rule: a registry name is an algorithm (``mprl``, ``ql``, ``mpc``, ``dqn``) or a
scripted player (``random``, ``tracker``, ``cpu``), and its class is ``<Algorithm>Player``
(``MPRLPlayer``, ``QLearningPlayer``, ``MPCPlayer``, ``DQNPlayer``, ``RandomPlayer``,
``TrackerPlayer``, ``CPUPlayer``). An algorithm that plays several worlds is one
:class:`~agents.base.TaskPlayer` whose world-specific part is a task chosen by the world
(``tasks = {"pong": PongHandover, "pendulum": PendulumHandover}``, named ``<World><Role>``, see
:mod:`agents.tasks`); its worlds are the keys of ``tasks``. Any other player names its worlds in its
``worlds`` class attribute (``("pong",)`` by default).

Parameters. A spec's parameters are the keyword arguments of the task's ``__init__`` (the
world-specific ones, e.g. Pong MPRL's ``h_y``) and of the player's ``__init__`` after the task (the
algorithm's, e.g. ``alpha``); an argument typed with a dataclass (``config: DQNConfig``) contributes its
fields. Their annotations give the type (int, float, bool, str) and the constraints
(``Annotated[float, Range(0, 1)]``, ``Annotated[str, OneOf("stay", "random")]``, see
:mod:`agents.parameters`); the class's ``world_defaults`` replaces the defaults that differ in a world.
:func:`create` checks every value given in the spec, and every world default, before anything is
built: a bad one raises :class:`~agents.parameters.ParameterError` naming the player, the parameter,
the value and what is allowed; an unknown parameter a :class:`~agents.spec.SpecError`.

Built-in players are listed in :data:`BUILTIN_AGENTS` under each world their class plays (imported
lazily, so the CLI starts fast; a test checks the lists agree with the classes). Third-party players
register through the ``arena.agents`` entry-point group: the entry point's name is the player's name
and its object an :class:`~agents.base.Agent` subclass (a ``TaskPlayer`` or one with ``worlds``)::

    [project.entry-points."arena.agents"]
    myplayer = "mypackage.player:MyPlayer"
"""

from __future__ import annotations

import difflib
import importlib
import inspect
import warnings
from dataclasses import dataclass, replace
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

from agents.base import Agent, CheckpointError
from agents.parameters import Argument, Parameter, arguments
from agents.shipped import shipped_checkpoint
from agents.spec import FRESH, AgentSpec, SpecError, parse_spec
from arena.core.errors import UserError

WORLDS = ("pong", "pendulum")
BUILTIN_AGENTS: dict[str, dict[str, str]] = {
    "pong": {
        "random": "agents.scripted.random:RandomPlayer",
        "tracker": "agents.scripted.tracker:TrackerPlayer",
        "cpu": "agents.scripted.cpu:CPUPlayer",
        "human": "agents.scripted.human:HumanPlayer",
        "dqn": "agents.dqn.player:DQNPlayer",
        "mpc": "agents.mpc.player:MPCPlayer",
        "ql": "agents.qlearning.player:QLearningPlayer",
        "mprl": "agents.mprl.player:MPRLPlayer",
        "mprl-plus": "agents.mprl.plus:MPRLPlusPlayer",
    },
    "pendulum": {
        "dqn": "agents.dqn.player:DQNPlayer",
        "mpc": "agents.mpc.player:MPCPlayer",
        "ql": "agents.qlearning.player:QLearningPlayer",
        "mprl": "agents.mprl.player:MPRLPlayer",
    },
}
ENTRY_POINT_GROUP = "arena.agents"


class UnknownAgentError(UserError, LookupError):
    """No player of that name for that world."""


@dataclass(frozen=True)
class AgentEntry:
    """One registered player in one world."""

    name: str
    world: str
    cls: type[Agent]

    @property
    def task(self) -> type | None:
        """The task class this world gives a :class:`~agents.base.TaskPlayer` (None for other players)."""
        tasks = getattr(self.cls, "tasks", None)
        return None if tasks is None else tasks[self.world]

    @property
    def summary(self) -> str:
        """The first line of the class's docstring, completed by the task's in this world."""
        lines = [(inspect.getdoc(part) or "").split("\n\n")[0].replace("\n", " ") for part in (self.cls, self.task)]
        return " ".join(line for line in lines if line)

    @property
    def world_defaults(self) -> dict[str, Any]:
        """The defaults that differ in this world (``world_defaults[world]`` of the class)."""
        return getattr(self.cls, "world_defaults", {}).get(self.world, {})

    def _arguments(self) -> tuple[list[Argument], list[Argument]]:
        """The task's constructor arguments and the player's (after the task)."""
        task = self.task
        if task is None:
            return [], arguments(self.cls.__init__)
        return arguments(task.__init__), arguments(self.cls.__init__, skip=1)

    @property
    def parameters(self) -> list[Parameter]:
        """The spec parameters, the task's first, with this world's defaults."""
        defaults = self.world_defaults
        return [
            replace(parameter, default=defaults[parameter.name]) if parameter.name in defaults else parameter
            for part in self._arguments()
            for argument in part
            for parameter in argument.parameters
        ]

    def build(self, params: dict[str, Any]) -> Agent:
        """The player with the spec's ``params`` (checked here) and the defaults for the rest."""
        by_name = {parameter.name: parameter for parameter in self.parameters}
        for key in params:
            if key not in by_name:
                known = ", ".join(by_name) or "none"
                raise SpecError(f"agent {self.name!r} has no parameter {key!r} (parameters: {known})")
        values = {}
        for name, parameter in by_name.items():
            if name in params or name in self.world_defaults:
                values[name] = parameter.check(self.name, params.get(name, parameter.default))
            elif parameter.default is not inspect.Parameter.empty:
                values[name] = parameter.default
            else:
                raise SpecError(f"agent {self.name!r} needs parameter {name!r}")
        task_arguments, player_arguments = self._arguments()
        kwargs = {argument.name: argument.value(values) for argument in player_arguments}
        if self.task is None:
            return self.cls(**kwargs)
        task = self.task(**{argument.name: argument.value(values) for argument in task_arguments})
        return self.cls(task, **kwargs)


def _load(target: str) -> type[Agent]:
    module, _, attribute = target.partition(":")
    return getattr(importlib.import_module(module), attribute)


class PluginWarning(UserWarning):
    """A plugin that cannot be loaded: it is skipped, and the other players work."""


_SKIPPED: set[str] = set()  # the plugins skipped so far (their entry points' values), each warned about once


def _plugins() -> dict[str, dict[str, type[Agent]]]:
    """The players of the ``arena.agents`` entry points, by world; one that fails to load (its module does
    not import, or it is not a player class) is skipped with a :class:`PluginWarning` naming it."""
    found: dict[str, dict[str, type[Agent]]] = {world: {} for world in WORLDS}
    for point in entry_points(group=ENTRY_POINT_GROUP):
        try:
            cls = point.load()
            worlds = cls.worlds
        except Exception as error:
            if point.value not in _SKIPPED:  # once a process, however often the plugins are looked up
                _SKIPPED.add(point.value)
                message = f"skipped player plugin {point.name} ({point.value}): {type(error).__name__}: {error}"
                warnings.warn(message, PluginWarning, stacklevel=2)
            continue
        for world in worlds:
            found.setdefault(world, {})[point.name] = cls
    return found


def names(world: str = "pong") -> list[str]:
    """Every player name registered for ``world``."""
    return sorted({*BUILTIN_AGENTS.get(world, {}), *_plugins().get(world, {})})


def entry(name: str, world: str = "pong") -> AgentEntry:
    """The registered player ``name`` for ``world``; unknown names suggest the close ones."""
    builtin = BUILTIN_AGENTS.get(world, {})
    if name in builtin:
        return AgentEntry(name, world, _load(builtin[name]))
    plugin = _plugins().get(world, {}).get(name)
    if plugin is not None:
        return AgentEntry(name, world, plugin)
    close = difflib.get_close_matches(name, names(world), n=3, cutoff=0.5)
    hint = f"; did you mean {', '.join(close)}?" if close else f"; known: {', '.join(names(world))}"
    elsewhere = [other for other in WORLDS if other != world and name in names(other)]
    if elsewhere:
        hint = f" (it plays {', '.join(elsewhere)})" + hint
    raise UnknownAgentError(f"unknown {world} agent {name!r}{hint}")


def entries(world: str = "pong") -> list[AgentEntry]:
    """Every registered player of ``world``."""
    return [entry(name, world) for name in names(world)]


def _params(found: AgentEntry, parsed: AgentSpec) -> dict[str, Any]:
    """The spec's parameters, with what ``@fresh`` means for this player (``pretrained=false`` where the
    bare name would start from a shipped checkpoint); a checkpoint for a player that takes none is refused."""
    if parsed.checkpoint and not found.cls.takes_checkpoint:
        raise SpecError(f"{parsed.name} takes no checkpoint (got @{parsed.checkpoint}): {found.summary}")
    params = dict(parsed.params)
    if parsed.checkpoint == FRESH and any(p.name == "pretrained" for p in found.parameters):
        params.setdefault("pretrained", False)
    return params


def canonical(spec: str | AgentSpec, world: str = "pong") -> str:
    """The one spelling of the player a spec names in ``world``, for comparing, storing and showing specs:
    every value converted to its parameter's type and written one way (``deadzone=3.0`` is written
    ``deadzone=3``, ``lr=1e-5`` ``lr=1e-05``), the parameters left at their default dropped, the rest
    sorted, and ``@fresh`` written as what it means (``dqn(pretrained=false)``; nothing for a player that
    starts untrained anyway). So ``tracker(deadzone=2)``, ``tracker( deadzone=2.0 )`` and ``tracker`` are
    one player. A checkpoint path is kept as written. Refuses what :func:`create` refuses of the spec
    itself (an unknown name or parameter, a bad value), without building the player or reading its
    checkpoint."""
    parsed = parse_spec(spec) if isinstance(spec, str) else spec
    found = entry(parsed.name, world)
    by_name = {parameter.name: parameter for parameter in found.parameters}
    params = {}
    for key, value in _params(found, parsed).items():
        if key not in by_name:
            known = ", ".join(by_name) or "none"
            raise SpecError(f"agent {found.name!r} has no parameter {key!r} (parameters: {known})")
        checked = by_name[key].check(found.name, value)
        default = by_name[key].default
        if type(checked) is type(default) and checked == default:
            continue
        if isinstance(checked, float) and checked.is_integer() and abs(checked) < 2**53:
            checked = int(checked)  # written 6, as typed most often (h_y=6); -0.0 is 0
        params[key] = checked
    checkpoint = None if parsed.checkpoint == FRESH else parsed.checkpoint
    return str(AgentSpec(parsed.name, params, checkpoint))


def create(spec: str | AgentSpec, world: str = "pong") -> Agent:
    """Build the agent a spec names in ``world``, every parameter checked first, with its checkpoint
    loaded if the spec gives one; ``NAME@fresh`` is the untrained player (``pretrained=false`` for a
    player that would otherwise start from a shipped checkpoint)."""
    parsed = parse_spec(spec) if isinstance(spec, str) else spec
    found = entry(parsed.name, world)
    agent = found.build(_params(found, parsed))
    path = _checkpoint(found, parsed, agent)
    if path is not None:
        agent.start_from(path)
    return agent


def checkpoint_file(spec: str | AgentSpec, world: str = "pong") -> Path | None:
    """The file the player a spec names in ``world`` is loaded from (:func:`create`): its spec's
    checkpoint, or the shipped one of a ``pretrained`` player; None for a player that loads none. The
    player is built (its parameters checked) only when its spec names a checkpoint or it has a
    ``pretrained`` parameter: which shipped file it loads depends on them."""
    parsed = parse_spec(spec) if isinstance(spec, str) else spec
    found = entry(parsed.name, world)
    if parsed.checkpoint is None and not any(parameter.name == "pretrained" for parameter in found.parameters):
        return None
    return _checkpoint(found, parsed, found.build(_params(found, parsed)))


def _checkpoint(found: AgentEntry, parsed: AgentSpec, agent: Agent) -> Path | None:
    if parsed.checkpoint and parsed.checkpoint != FRESH:
        return Path(parsed.checkpoint)
    return _shipped(found, agent) if agent.pretrained else None


def _shipped(found: AgentEntry, agent: Agent) -> Path:
    """The shipped checkpoint a ``pretrained`` player starts from (:mod:`agents.shipped`)."""
    variant = agent.checkpoint_variant
    path = shipped_checkpoint(found.world, found.name, variant)
    if path is None or not path.is_file():
        of = f" for {variant}" if variant else ""
        raise CheckpointError(
            f"no shipped {found.name} checkpoint{of} in {found.world}; play {found.name}@fresh to start "
            f"untrained, or load a trained one with {found.name}@FILE"
        )
    return path
