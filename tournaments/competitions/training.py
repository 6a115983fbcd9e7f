"""Online learning against one opponent, game by game: the loop behind ``arena train`` and the
paper's experiments (Figures 3 and 4). An *episode* is one game to 21, as in the paper; the learning
curve is the game reward (own points − opponent points) per episode."""

from __future__ import annotations

import csv
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from agents.base import Agent
from arena.worlds.pong.scoreboard import DEFAULT_MAX_STEPS
from tournaments.play.match import GameResult, create_agents, play_match

CURVE_FIELDS = ("episode", "game_reward", "points", "opponent_points", "steps", "truncated", "wall_s")


@dataclass(frozen=True)
class EpisodeRecord:
    """One episode of a learning curve, with the learner's statistics after it."""

    episode: int  # 1-based
    game_reward: int
    points: int
    opponent_points: int
    steps: int
    truncated: bool
    wall_s: float
    stats: dict[str, float]


def train(
    agent: str,
    opponent: str,
    episodes: int,
    seed: int,
    points_to_win: int = 21,
    max_steps: int = DEFAULT_MAX_STEPS,
    on_episode: Callable[[EpisodeRecord], None] | None = None,
) -> tuple[Agent, list[EpisodeRecord]]:
    """Let ``agent`` (right paddle) learn for ``episodes`` games against ``opponent``; returns the trained
    agent and its learning curve."""
    agents = create_agents(agent, opponent, learn=True)
    curve: list[EpisodeRecord] = []

    def record(index: int, game: GameResult) -> None:
        entry = EpisodeRecord(
            episode=index + 1,
            game_reward=game.game_reward("right"),
            points=game.points["right"],
            opponent_points=game.points["left"],
            steps=game.steps,
            truncated=game.truncated,
            wall_s=game.wall_s,
            stats=game.stats["right"],
        )
        curve.append(entry)
        if on_episode is not None:
            on_episode(entry)

    play_match(
        agent,
        opponent,
        episodes,
        seed,
        points_to_win=points_to_win,
        max_steps=max_steps,
        learn=True,
        agents=agents,
        on_game=record,
    )
    return agents["right"], curve


def write_curve(path: Path, curve: list[EpisodeRecord]) -> None:
    """The learning curve as CSV: one row per episode, the learner's statistics as extra columns."""
    stat_names = sorted({name for entry in curve for name in entry.stats})
    with open(path, "w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow([*CURVE_FIELDS, *stat_names])
        for e in curve:
            row = [e.episode, e.game_reward, e.points, e.opponent_points, e.steps, int(e.truncated), f"{e.wall_s:.3f}"]
            writer.writerow(row + [f"{e.stats.get(name, float('nan')):.6g}" for name in stat_names])
