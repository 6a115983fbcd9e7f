"""``arena pendulum``: the pendulum league (the paper's inverted-pendulum experiment) with a Rich table,
JSON and the Fig. 6 plots."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from agents.spec import split_specs
from arena.cli.commands.common import (
    JsonOption,
    OverwriteOption,
    SeedOption,
    check_distinct,
    check_output,
    console,
    fail,
    require_positive,
    reserve_stdout,
    user_errors,
    write_json_output,
)
from arena.worlds.pendulum.physics import DYNAMICS

if TYPE_CHECKING:
    from tournaments.results.configs import LeagueConfig
    from tournaments.results.league import LeagueResult
    from tournaments.results.records import Episode
    from tournaments.results.store import ResultStore


def pendulum(
    agents: Annotated[
        str, typer.Option(help="Comma-separated pendulum player specs, e.g. mprl,ql,mpc.")
    ] = "mprl,ql,mpc",
    episodes: Annotated[int, typer.Option(help="Episodes each player learns/plays per seed.")] = 20,
    seeds: Annotated[int, typer.Option(help="Independent runs, each with a fresh player.")] = 3,
    seed: SeedOption = 0,
    max_steps: Annotated[
        int | None, typer.Option(help="Steps per episode (dt = 0.01 s); default 1000, or 450 with --actuator authors.")
    ] = None,
    actuator: Annotated[
        str,
        typer.Option(
            help="The cart's actuator: speed (the speed servo) or authors (the authors' code: ±125 N bang-bang "
            "force, 450-step episodes, a small random angle kick every step)."
        ),
    ] = "speed",
    dynamics: Annotated[
        str,
        typer.Option(
            help="The cart-pole's equations: inverted (the true inverted pendulum) or authors (the authors' "
            "code's, whose θ = π, where the pole is held, is the hanging, stable position); the players are "
            "the same."
        ),
    ] = "inverted",
    json_path: JsonOption = None,
    plots: Annotated[Path | None, typer.Option(help="Write theta.png and violations.png into this directory.")] = None,
    db: Annotated[
        Path | None,
        typer.Option(help="Store the league in this SQLite results file as it goes; the same command resumes it."),
    ] = None,
    overwrite: OverwriteOption = False,
) -> None:
    """Balance the paper's inverted pendulum with each player on the same seeded episodes and compare
    reward, time upright and safety violations.

    Example: arena pendulum --agents mprl,ql,mpc --episodes 20 --seeds 3 --plots plots/ --db results.sqlite
    """
    from arena.worlds.pendulum.env import EPISODE_STEPS
    from tournaments.competitions.league import league_config, league_store
    from tournaments.reports.tables import league_table

    _check_choices(actuator, dynamics)
    max_steps = EPISODE_STEPS[actuator] if max_steps is None else max_steps
    require_positive(episodes=episodes, seeds=seeds, max_steps=max_steps)
    _check_files(json_path, db, plots, overwrite)
    with user_errors():
        config = league_config(split_specs(agents), episodes, seeds, seed, max_steps, actuator, dynamics)
        with league_store(db) as store:
            result = _league_with_progress(config, store, db)
    console.print(league_table(result))
    write_json_output(json_path, {"league": result.to_dict()})
    if plots is not None:
        _write_plots(result, plots)


def _check_choices(actuator: str, dynamics: str) -> None:
    """Refuse an actuator or dynamics the pendulum does not have."""
    from arena.worlds.pendulum.env import ACTUATORS

    if actuator not in ACTUATORS:
        fail(f"--actuator is one of {', '.join(ACTUATORS)}, not {actuator!r}")
    if dynamics not in DYNAMICS:
        fail(f"--dynamics is one of {', '.join(DYNAMICS)}, not {dynamics!r}")


def _check_files(json_path: Path | None, db: Path | None, plots: Path | None, overwrite: bool) -> None:
    """Make sure the outputs can be written and are distinct files (``--plots`` made if it is new); status
    lines leave standard output to ``--json -``."""
    from arena.cli.commands.results import results_files
    from tournaments.reports.figures.league import PLOT_NAMES

    check_output(json_path, overwrite, stdout=True)
    plot_paths = {f"--plots' {name}": plots / name for name in PLOT_NAMES} if plots is not None else {}
    stored = results_files(db, "--db") if db is not None else {}
    check_distinct({"--json": json_path, **stored, **plot_paths})
    reserve_stdout(json_path)
    if plots is not None:
        _plots_folder(plots)
        for path in plot_paths.values():
            check_output(path, overwrite)


def _write_plots(result: LeagueResult, plots: Path) -> None:
    """The Fig. 6 plots into ``plots``, a line for each."""
    from tournaments.reports.figures.league import write_plots

    with user_errors():
        written = write_plots(result, plots)
    for path in written:
        console.print(f"plot written to {escape(str(path))}", highlight=False, soft_wrap=True)


def _plots_folder(plots: Path) -> None:
    """``--plots``: an existing folder, or a new one made for it (with its parents), as ``--out`` is."""
    if plots.exists() and not plots.is_dir():
        fail(f"--plots {plots} is not a directory")
    try:
        plots.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        fail(f"cannot create --plots {plots}: {error.strerror}")


def _league_with_progress(config: LeagueConfig, store: ResultStore, db: Path | None) -> LeagueResult:
    from tournaments.competitions.league import run_league

    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, console=console, transient=True) as progress:
        task = progress.add_task("starting", total=len(config.agents) * config.episodes * config.seeds)

        def on_start(done: int, total: int) -> None:
            if done and db is not None:
                console.print(
                    f"resuming the league in {escape(str(db))}: {done} of {total} episodes already played",
                    soft_wrap=True,
                    highlight=False,
                )
            progress.update(task, completed=done)

        def on_episode(spec: str, run: int, index: int, episode: Episode) -> None:
            progress.update(task, advance=1, description=f"{escape(spec)} seed {run + 1} episode {index + 1}")

        result = run_league(config, store, on_start, on_episode)
    if db is not None:
        league = store.start(result.config)
        console.print(f"league {league.id} stored in {escape(str(db))}", soft_wrap=True, highlight=False)
    return result
