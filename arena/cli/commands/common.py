"""What every subcommand shares: the consoles, one-line errors with exit code 2, and safe output files."""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import NoReturn

import typer
from rich.console import Console

from arena.core.errors import UserError

console = Console()
error_console = Console(stderr=True)
USAGE_EXIT_CODE = 2
FAILED_EXIT_CODE = 1  # the command ran, but some of its work (a match, a run) failed; the failures are named
INTERRUPTED_EXIT_CODE = 130
DEFAULT_RESULTS = Path("arena-results.sqlite")  # the results file of `arena tournament` and `arena results`


def fail(message: str) -> NoReturn:
    """Print ``error: message`` on one line to stderr and exit with code 2."""
    error_console.print(f"[bold red]error:[/] {message}", highlight=False, soft_wrap=True)
    raise typer.Exit(USAGE_EXIT_CODE)


@contextmanager
def user_errors() -> Iterator[None]:
    """Turn a :class:`~arena.core.errors.UserError` raised inside the block into :func:`fail`."""
    try:
        yield
    except UserError as error:
        fail(str(error))


def require_positive(**values: int) -> None:
    """Refuse counts below 1 (``--games 0``) with one line naming the option."""
    for name, value in values.items():
        if value < 1:
            fail(f"--{name.replace('_', '-')} must be at least 1, got {value}")


def check_output(path: Path | None, overwrite: bool = False) -> None:
    """Make sure ``path`` can be written before any work starts, and never replace earlier results
    unless ``overwrite`` is given."""
    if path is None:
        return
    if path.is_dir():
        fail(f"{path} is a directory, not a file")
    if path.exists() and not overwrite:
        fail(f"{path} already exists; pass --overwrite to replace it")
    parent = path.parent if str(path.parent) else Path(".")
    if not parent.is_dir():
        fail(f"cannot write {path}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK):
        fail(f"cannot write {path}: directory {parent} is not writable")
