"""``arena train AGENT --vs OPPONENT``: online learning with a live running mean, then the learning curve
(CSV + PNG) and the checkpoint in the output directory. Tabular players learn over ``--episodes`` games;
``dqn`` over ``--steps`` env steps (:func:`arena.cli.commands.train_dqn.train_dqn`, whose hyperparameters
``arena train-dqn`` exposes)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from agents import registry
from agents.spec import parse_spec
from arena.cli.commands.common import console, fail, require_positive, user_errors
from arena.cli.commands.train_dqn import train_dqn
from tournaments.competitions.training import EpisodeRecord, train, write_curve
from tournaments.play.match import is_cpu
from tournaments.reports.curve_figures import plot_curves

CURVE_CSV, CURVE_PNG, CHECKPOINT = "curve.csv", "curve.png", "agent.ckpt"


def train_command(
    agent: Annotated[str, typer.Argument(help="Learning player spec (right paddle), e.g. mprl(h_y=6).")],
    vs: Annotated[str, typer.Option("--vs", help="Opponent spec (left paddle); 'cpu' for the Atari.")] = "cpu",
    episodes: Annotated[int, typer.Option(help="Episodes (games to --points) to learn over.")] = 50,
    steps: Annotated[int | None, typer.Option(help="Env steps to learn over (dqn only; default 500000).")] = None,
    seed: Annotated[int, typer.Option(help="Seed; the same seed gives the same run.")] = 0,
    points: Annotated[int, typer.Option(help="Points that win a game (21 in Atari Pong).")] = 21,
    out: Annotated[Path, typer.Option(help="Directory for curve.csv, curve.png and agent.ckpt (must be new).")] = Path(
        "runs/train"
    ),
) -> None:
    """Let AGENT learn online against --vs for --episodes games; write the learning curve and checkpoint.

    Examples: arena train mprl --vs cpu --episodes 50 --seed 0 --out runs/mprl-s0
              arena train dqn --vs cpu --steps 300000 --seed 0 --out runs/dqn
    """
    with user_errors():
        spec = parse_spec(agent)
        if spec.name == "dqn":
            if spec.params or spec.checkpoint:
                fail("arena train dqn takes its settings as options; see arena train-dqn --help")
            train_dqn(vs=vs, steps=500_000 if steps is None else steps, seed=seed, out=out, points=points)
            return
    if steps is not None:
        fail("--steps is for dqn; tabular players learn over --episodes")
    require_positive(episodes=episodes, points=points)
    if out.exists():
        fail(f"{out} already exists; choose a new --out directory")
    with user_errors():
        if is_cpu(agent):
            fail("the Atari CPU does not learn; give a learning player as AGENT")
        learner = registry.entry(spec.name)
        if not learner.cls.learns:
            fail(f"{learner.name!r} does not learn; `arena play` plays it")
        parse_spec(vs)
        out.mkdir(parents=True)
        trained, curve = _train_with_progress(agent, vs, episodes, seed, points)
    write_curve(out / CURVE_CSV, curve)
    plot_curves(out / CURVE_PNG, {f"{agent} vs {vs}": {agent: [[e.game_reward for e in curve]]}}, f"seed {seed}")
    trained.save(out / CHECKPOINT)
    last = curve[-1].stats
    mean = sum(e.game_reward for e in curve) / len(curve)
    console.print(f"mean game reward {mean:+.2f} over {len(curve)} episodes; stats after the last: {_fmt(last)}")
    console.print(
        f"wrote {out / CURVE_CSV}, {out / CURVE_PNG} and {out / CHECKPOINT} (load with {agent}@{out / CHECKPOINT})"
    )


def _fmt(stats: dict[str, float]) -> str:
    return ", ".join(f"{name}={value:.4g}" for name, value in stats.items()) or "none"


def _train_with_progress(agent: str, vs: str, episodes: int, seed: int, points: int):
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, console=console) as progress:
        task = progress.add_task(f"{agent} vs {vs}", total=episodes)
        total = [0]

        def on_episode(entry: EpisodeRecord) -> None:
            total[0] += entry.game_reward
            progress.update(
                task,
                advance=1,
                description=f"{agent} vs {vs}: last {entry.game_reward:+d}, mean {total[0] / entry.episode:+.2f}",
            )

        return train(agent, vs, episodes, seed, points_to_win=points, on_episode=on_episode)
