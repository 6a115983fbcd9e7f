"""Which players exist, for which env, and how a spec string becomes an :class:`~agents.base.Agent`.

Built-in players are listed in :data:`BUILTIN_AGENTS` (imported lazily, so the CLI starts fast).
Third-party players register through the ``arena.agents`` entry-point group: the entry point's name
is the player's name and its object an :class:`~agents.base.Agent` subclass whose ``envs`` class
attribute names the envs it plays (``("pong",)`` by default)::

    [project.entry-points."arena.agents"]
    myplayer = "mypackage.player:MyPlayer"

Parameters are the keyword arguments of the class's ``__init__``; their annotations (int, float,
bool, str) say how spec values are checked and converted.
"""

from __future__ import annotations

import difflib
import importlib
import inspect
import typing
from dataclasses import dataclass
from importlib.metadata import entry_points
from typing import Any

from agents.base import Agent
from agents.spec import AgentSpec, SpecError, parse_spec
from arena.core.errors import UserError

ENVS = ("pong", "pendulum")
BUILTIN_AGENTS: dict[str, dict[str, str]] = {
    "pong": {
        "random": "agents.random_agent:RandomAgent",
        "tracker": "agents.tracker:TrackerAgent",
        "cpu": "agents.cpu:AtariCPU",
        "dqn": "agents.dqn:DQNAgent",
        "mpc": "agents.mpc:MPCAgent",
        "ql": "agents.pong_learners:PongQL",
        "mprl": "agents.pong_learners:PongMPRL",
    },
    "pendulum": {
        "mprl": "agents.pendulum_players:PendulumMPRL",
        "ql": "agents.pendulum_players:PendulumQL",
        "mpc": "agents.pendulum_players:PendulumMPCPlayer",
    },
}
ENTRY_POINT_GROUP = "arena.agents"


class UnknownAgentError(UserError, LookupError):
    """No player of that name for that env."""


@dataclass(frozen=True)
class Parameter:
    name: str
    kind: type
    default: Any


@dataclass(frozen=True)
class AgentEntry:
    """One registered player."""

    name: str
    env: str
    cls: type[Agent]

    @property
    def summary(self) -> str:
        return (inspect.getdoc(self.cls) or "").split("\n")[0]

    @property
    def parameters(self) -> list[Parameter]:
        hints = typing.get_type_hints(self.cls.__init__)
        skipped = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)
        return [
            Parameter(p.name, hints.get(p.name, str), p.default)
            for p in inspect.signature(self.cls.__init__).parameters.values()
            if p.name != "self" and p.kind not in skipped
        ]


def _load(target: str) -> type[Agent]:
    module, _, attribute = target.partition(":")
    return getattr(importlib.import_module(module), attribute)


def _plugins() -> dict[str, dict[str, type[Agent]]]:
    found: dict[str, dict[str, type[Agent]]] = {env: {} for env in ENVS}
    for point in entry_points(group=ENTRY_POINT_GROUP):
        cls = point.load()
        for env in getattr(cls, "envs", ("pong",)):
            found.setdefault(env, {})[point.name] = cls
    return found


def names(env: str = "pong") -> list[str]:
    """Every player name registered for ``env``."""
    return sorted({*BUILTIN_AGENTS.get(env, {}), *_plugins().get(env, {})})


def entry(name: str, env: str = "pong") -> AgentEntry:
    """The registered player ``name`` for ``env``; unknown names suggest the close ones."""
    builtin = BUILTIN_AGENTS.get(env, {})
    if name in builtin:
        return AgentEntry(name, env, _load(builtin[name]))
    plugin = _plugins().get(env, {}).get(name)
    if plugin is not None:
        return AgentEntry(name, env, plugin)
    close = difflib.get_close_matches(name, names(env), n=3, cutoff=0.5)
    hint = f"; did you mean {', '.join(close)}?" if close else f"; known: {', '.join(names(env))}"
    elsewhere = [other for other in ENVS if other != env and name in names(other)]
    if elsewhere:
        hint = f" (it plays {', '.join(elsewhere)})" + hint
    raise UnknownAgentError(f"unknown {env} agent {name!r}{hint}")


def entries(env: str = "pong") -> list[AgentEntry]:
    return [entry(name, env) for name in names(env)]


def _convert(entry_: AgentEntry, key: str, value: Any) -> Any:
    by_name = {p.name: p for p in entry_.parameters}
    if key not in by_name:
        known = ", ".join(by_name) or "none"
        raise SpecError(f"agent {entry_.name!r} has no parameter {key!r} (parameters: {known})")
    kind = by_name[key].kind
    if kind is float and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if kind in (int, float, bool, str) and type(value) is not kind:
        raise SpecError(f"parameter {key!r} of {entry_.name!r} takes a {kind.__name__}, got {value!r}")
    return value


def create(spec: str | AgentSpec, env: str = "pong") -> Agent:
    """Build the agent a spec names, with its parameters and (if given) its checkpoint loaded."""
    parsed = parse_spec(spec) if isinstance(spec, str) else spec
    found = entry(parsed.name, env)
    kwargs = {key: _convert(found, key, value) for key, value in parsed.params.items()}
    agent = found.cls(**kwargs)
    if parsed.checkpoint:
        agent.load(parsed.checkpoint)
    return agent
