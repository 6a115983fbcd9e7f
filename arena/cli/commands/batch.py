"""``arena batch CONFIG.toml``: a declared evaluation run (tournaments and matches), resumable, with a report."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

from arena.cli.commands.common import FAILED_EXIT_CODE, Tally, console, resumable, user_errors


def _say(line: str) -> None:
    """One progress line, never wrapped (logs of a container are read with grep), printed as it is (specs
    and paths are not Rich markup)."""
    console.print(line, soft_wrap=True, highlight=False, markup=False)


def batch(
    config: Annotated[Path, typer.Argument(help="Batch config (TOML); see examples/batch.toml.")],
    out: Annotated[Path | None, typer.Option(help="Output folder (default: the config's `out`).")] = None,
) -> None:
    """Run every job of a batch config and write OUT/results.sqlite, OUT/JOB.json, plots and OUT/report.html.

    The whole config is checked before anything runs. Rerunning the same config with the same OUT resumes:
    finished matches are kept, the rest are played. Exits with 1 if any match failed (the report lists them).

    Example: arena batch examples/batch.toml --out out/batch
    """
    from tournaments.batch.config import load_config
    from tournaments.batch.run import REPORT, run_batch

    with user_errors():
        loaded, text = load_config(config)
        folder = out if out is not None else Path(loaded.out)
        tally = Tally("jobs", total=len(loaded.jobs))
        with resumable(tally, folder):
            failed = run_batch(loaded, text, folder, f"Batch report: {config.name}", _say, tally.one_more)
    if failed:
        console.print(f"[red]{failed} match(es) failed[/]; see {escape(str(folder / REPORT))}", soft_wrap=True)
        raise typer.Exit(FAILED_EXIT_CODE)
