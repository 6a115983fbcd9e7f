"""``arena agents``: the registered players of each world, their parameters, defaults and allowed values."""

from __future__ import annotations

from typing import Annotated

import typer
from rich.table import Table

from agents import registry
from agents.shipped import SHIPPED
from arena.cli.commands.common import console, fail


def agents(
    env: Annotated[str | None, typer.Option(help="Only the players of this world (pong or pendulum).")] = None,
) -> None:
    """List the players you can name in a spec, with their parameters, defaults and allowed values.

    A default marked * differs between the worlds the player plays. "plays" says what the bare name
    resolves to: a learner's shipped checkpoint, or the untrained learner; NAME@fresh is always untrained.
    """
    worlds = registry.WORLDS if env is None else (env,)
    if env is not None and env not in registry.WORLDS:
        fail(f"unknown env {env!r}; known worlds: {', '.join(registry.WORLDS)}")
    for world in worlds:
        table = Table(title=f"{world} players", caption="* the default differs between worlds")
        for column in ("name", "plays", "parameters", "description"):
            table.add_column(column)
        for entry in registry.entries(world):
            differs = _differing_defaults(entry)
            params = "\n".join(
                f"{p.name}={p.default!r}{'*' if p.name in differs else ''}  ({p.allowed})" for p in entry.parameters
            )
            table.add_row(entry.name, _plays(entry), params or "-", entry.summary)
        console.print(table)


def _plays(entry: registry.AgentEntry) -> str:
    """What the bare name plays (see the command's help)."""
    if not entry.cls.learns:
        return "-"
    if not any(p.name == "pretrained" and p.default is True for p in entry.parameters):
        return "untrained"
    files = [file for (world, name, _), file in SHIPPED.items() if (world, name) == (entry.world, entry.name)]
    return f"shipped {', '.join(files)}" if files else "shipped checkpoint (missing)"


def _differing_defaults(entry: registry.AgentEntry) -> set[str]:
    """The parameters whose default in ``entry``'s world is not their default in another world."""
    mine = {p.name: p.default for p in entry.parameters}
    others = [registry.entry(entry.name, world) for world in entry.cls.worlds if world != entry.world]
    return {p.name for other in others for p in other.parameters if p.name in mine and mine[p.name] != p.default}
