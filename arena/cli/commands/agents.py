"""``arena agents``: the registered players of each env and their parameters."""

from __future__ import annotations

from typing import Annotated

import typer
from rich.table import Table

from agents import registry
from arena.cli.commands.common import console, fail


def agents(
    env: Annotated[str | None, typer.Option(help="Only the players of this env (pong or pendulum).")] = None,
) -> None:
    """List the players you can name in a spec, with their parameters and defaults."""
    envs = registry.ENVS if env is None else (env,)
    if env is not None and env not in registry.ENVS:
        fail(f"unknown env {env!r}; known: {', '.join(registry.ENVS)}")
    for name in envs:
        table = Table(title=f"{name} players")
        for column in ("name", "parameters", "description"):
            table.add_column(column)
        for entry in registry.entries(name):
            params = ", ".join(f"{p.name}={p.default!r}" for p in entry.parameters) or "-"
            table.add_row(entry.name, params, entry.summary)
        console.print(table)
