"""The paper's thesis at the arena's scale: does a league-trained learner beat the same player with learning
off, against the same pool, on the same games? And how fast does it learn, game after game?

* *The ablation.* Each training run (``--runs``, folders of ``arena train``) gives one seed: its learner
  (``PLAYER@RUN/agent.ckpt``) and the control (``--control``, the same player with learning off) play the
  same seeded games (``arena play``'s games for ``--seed`` + the run's seed, from its default openings)
  against every opponent of ``--pool``, from both seats (the Atari CPU only from the right). The
  learner's game reward minus the control's, game by game, is the paired difference: its mean per
  opponent and seat, per seed, and over the seeds (a 95 % Student-t interval over the seeds' means, and
  one over all paired games).
* *The learning curves* (``--figure``): the training game reward of each run against the games played,
  a running mean over ``--window`` games, the mean over the runs of each player with its 95 % band
  (``--runs`` and ``--compare NAME=RUN,RUN...``).

It prints Markdown tables.

    .venv/bin/python benchmarks/league_ablation.py --player mprl-plus --control 'mprl-plus(alpha=0)@fresh' \
        --runs RUN0,RUN1,RUN2 --pool mpc,mprl,tracker,cpu --games 4 --seed 300 [--compare dqn=RUN]
        [--figure docs/results/league_learning.png] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from agents.entrants import resolve
from tournaments.play.match import play_match
from tournaments.play.openings import TOURNAMENT
from tournaments.play.rules import GameRules
from tournaments.results.records import CurvePoint
from tournaments.results.statistics import mean_ci95
from tournaments.results.store import ResultStore


@dataclass(frozen=True)
class Games:
    """``games`` games of ``player`` against ``opponent`` from ``side``, the games of ``arena play`` for ``seed``."""

    player: str
    opponent: str
    side: str
    games: int
    seed: int

    def rewards(self) -> list[int]:
        """The player's game reward in each game."""
        import torch  # the learned players' networks: one thread per process

        torch.set_num_threads(1)
        right, left = (self.player, self.opponent) if self.side == "right" else (self.opponent, self.player)
        match = play_match(resolve(right), resolve(left), self.games, self.seed, GameRules(openings=TOURNAMENT))
        return [game.game_reward(self.side) for game in match.games]


def interval(values: list[float]) -> str:
    mean, half = mean_ci95(values)
    return f"{mean:+.2f}" if half is None else f"{mean:+.2f} [{mean - half:+.2f}, {mean + half:+.2f}]"


def training_seed(run: Path) -> int:
    return int(json.loads((run / "agent.json").read_text())["training"]["seed"])


def training_games(run: Path) -> list[CurvePoint]:
    """The run's training games, in the order they were played."""
    with ResultStore(run / "results.sqlite", readonly=True) as store:
        curve = store.curve(store.trainings()[-1])
    return [point for point in curve if point.kind == "train"]


def training_rewards(run: Path) -> list[float]:
    return [point.game_reward for point in training_games(run)]


def running_mean(values: list[float], window: int) -> np.ndarray:
    data = np.asarray(values, dtype=float)
    sums = np.cumsum(np.insert(data, 0, 0.0))
    counts = np.minimum(np.arange(1, len(data) + 1), window)
    return (sums[1:] - sums[np.maximum(np.arange(1, len(data) + 1) - window, 0)]) / counts


def ablation(args: argparse.Namespace, runs: list[Path]) -> None:
    pool = args.pool.split(",")
    fixtures = [
        (opponent, side) for opponent in pool for side in (("right",) if opponent == "cpu" else ("right", "left"))
    ]
    jobs: dict[tuple[int, str, str, str], Games] = {}
    for index, run in enumerate(runs):
        seed = args.seed + training_seed(run)
        for who, spec in (("learner", f"{args.player}@{run / 'agent.ckpt'}"), ("control", args.control)):
            for opponent, side in fixtures:
                jobs[(index, who, opponent, side)] = Games(spec, opponent, side, args.games, seed)
    with ProcessPoolExecutor(args.workers) as pool_:
        rewards = dict(zip(jobs, pool_.map(Games.rewards, jobs.values()), strict=True))
    print(f"| opponent | seat | {args.player} (learned) | control | paired difference |")
    print("|---|---|---|---|---|")
    for opponent, side in fixtures:
        learned = [r for i in range(len(runs)) for r in rewards[(i, "learner", opponent, side)]]
        control = [r for i in range(len(runs)) for r in rewards[(i, "control", opponent, side)]]
        differences = [a - b for a, b in zip(learned, control, strict=True)]
        print(f"| `{opponent}` | {side} | {interval(learned)} | {interval(control)} | {interval(differences)} |")
    per_seed, every_game = [], []
    for index, run in enumerate(runs):
        differences = [a - b for opponent, side in fixtures for a, b in
                       zip(rewards[(index, "learner", opponent, side)], rewards[(index, "control", opponent, side)],
                           strict=True)]  # fmt: skip
        per_seed.append(float(np.mean(differences)))
        every_game.extend(differences)
        print(
            f"\nseed {training_seed(run)} ({run}): learned − control {per_seed[-1]:+.2f} over {len(differences)} games"
        )
    print(f"\nover the seeds: {interval(per_seed)} (n={len(per_seed)}); over all paired games: {interval(every_game)}")


def halves(name: str, folders: list[Path]) -> None:
    """Each opponent and seat's mean training game reward over the runs' first and second half of games."""
    print(f"\n| `{name}` against | seat | first half of the games | second half | games (first / second) |")
    print("|---|---|---|---|---|")
    halved = [(games[: len(games) // 2], games[len(games) // 2 :]) for games in map(training_games, folders)]
    fixtures = sorted({(p.opponent.split(":")[0], p.side) for first, second in halved for p in first + second})
    for opponent, side in fixtures:
        parts = [
            [p.game_reward for half in halves_ for p in half if (p.opponent.split(":")[0], p.side) == (opponent, side)]
            for halves_ in zip(*halved, strict=True)
        ]
        cells = " | ".join(interval(part) if part else "—" for part in parts)
        print(f"| `{opponent}` | {side} | {cells} | {len(parts[0])} / {len(parts[1])} |")


def curves(args: argparse.Namespace, runs: list[Path]) -> None:
    from tournaments.reports.figures.curves import learning_curves_figure

    players = {args.player: runs} | {
        name: [Path(run) for run in folders.split(",")]
        for name, _, folders in (item.partition("=") for item in args.compare)
    }
    panel: dict[str, list[list[float]]] = {}
    print(f"\n| player | runs | games | running mean of the last {args.window} games, after game G (G: mean) |")
    print("|---|---|---|---|")
    for name, folders in players.items():
        series = [running_mean(training_rewards(run), args.window) for run in folders]
        games = min(len(s) for s in series)
        panel[name] = [list(s[:games]) for s in series]
        marks = sorted({g for g in (10, 20, 30, 50, 100) if g <= games} | {games})
        means = ", ".join(f"{g}: {np.mean([s[g - 1] for s in series]):+.1f}" for g in marks)
        print(f"| `{name}` | {len(folders)} | {games} | {means} |")
        halves(name, folders)
    png = learning_curves_figure({f"league training games (running mean of {args.window})": panel})
    Path(args.figure).parent.mkdir(parents=True, exist_ok=True)
    Path(args.figure).write_bytes(png)
    print(f"\nwrote {args.figure}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--player", required=True, help="the learner's name, e.g. mprl-plus")
    parser.add_argument(
        "--control", required=True, help="the same player with learning off, e.g. 'mprl-plus(alpha=0)@fresh'"
    )
    parser.add_argument("--runs", required=True, help="comma-separated arena train folders, one per seed")
    parser.add_argument("--pool", default="mpc,mprl,tracker,cpu")
    parser.add_argument("--games", type=int, default=4, help="games per opponent, seat and seed")
    parser.add_argument("--seed", type=int, default=300, help="the match seed, plus each run's training seed")
    parser.add_argument(
        "--compare", action="append", default=[], metavar="NAME=RUN,RUN", help="other learners' runs for the figure"
    )
    parser.add_argument("--figure", help="write the learning curves here (PNG)")
    parser.add_argument("--window", type=int, default=10)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--no-ablation", action="store_true", help="only the learning curves")
    args = parser.parse_args()
    runs = [Path(run) for run in args.runs.split(",")]
    if not args.no_ablation:
        ablation(args, runs)
    if args.figure:
        curves(args, runs)


if __name__ == "__main__":
    main()
