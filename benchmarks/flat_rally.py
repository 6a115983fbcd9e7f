"""The flat rally: where the fair arena's seats are not one game in 21-point games.

Two players that stay while the ball is level with their paddle (``tracker``, ``mpc``) can enter a rally in
which the ball flies level (vertical velocity 0). Each game of ``arena play RIGHT vs LEFT --games N --seed S`` (default
openings, 21 points) is played with the right player watched: its longest rally (steps with the ball in
view without a break), the share of that rally's steps with the ball flying level and with both paddles
still, and each side's points scored before the rally, and after it with the step count they took. It
prints a Markdown table.

    .venv/bin/python benchmarks/flat_rally.py [--pairs tracker:tracker,mpc:tracker,tracker:mpc]
        [--games 6] [--seed 902] [--max-steps 20000]
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from functools import partial
from typing import Any

from agents import registry
from agents.base import Agent
from agents.entrants import resolve
from arena.worlds.pong.perception import PongFeatures
from arena.worlds.pong.scoreboard import DEFAULT_MAX_STEPS
from tournaments.play.match import MatchHooks, play_match
from tournaments.play.openings import TOURNAMENT
from tournaments.play.rules import GameRules


class Watched:
    """A player whose every observation's features are kept (the game loop asks it for its actions)."""

    def __init__(self, agent: Agent, seen: list[PongFeatures]) -> None:
        self.agent, self.seen = agent, seen

    def __getattr__(self, name: str) -> Any:
        return getattr(self.agent, name)

    def act(self, observation: dict) -> int:
        self.seen.append(PongFeatures.from_array(observation["features"]))
        return self.agent.act(observation)


@dataclass(frozen=True)
class Rally:
    """One game's longest rally and the points around it, from the right player's view."""

    steps: int
    level: float
    still: float
    before: tuple[int, int]
    after: tuple[int, int]
    after_steps: int


def longest_rally(seen: list[PongFeatures], scores: list[tuple[int, int]]) -> Rally:
    """The longest run of steps with the ball in view, and the (right, left) points before it and after it."""
    best, start, run_start = 0, 0, None
    for step, features in enumerate([*seen, None]):
        if features is not None and features.ball_visible:
            run_start = step if run_start is None else run_start
            continue
        if run_start is not None and step - run_start > best:
            best, start = step - run_start, run_start
        run_start = None
    rally = seen[start : start + best]
    level = sum(1 for features in rally if features.ball_vy == 0)
    still = sum(
        1 for now, then in zip(rally[1:], rally, strict=False)
        if now.paddle_y == then.paddle_y and now.opponent_y == then.opponent_y
    )  # fmt: skip
    before = scores[start - 1] if start > 0 else (0, 0)
    end = scores[-1]
    return Rally(best, level / max(1, best), still / max(1, best - 1), before, (end[0] - before[0], end[1] - before[1]),
                 len(scores) - (start + best))  # fmt: skip


def _keep_score(scores: list[tuple[int, int]], info: dict[str, Any]) -> None:
    """Keep the (right, left) points after a step, from the right player's info."""
    scores.append((int(info["points"]), int(info["opponent_points"])))


def watched_games(right: str, left: str, games: int, seed: int, max_steps: int) -> list[Rally]:
    """Each of ``arena play right vs left --games games --seed seed --max-steps max_steps``'s games, watched."""
    rallies = []
    for game in range(games):
        seen: list[PongFeatures] = []
        scores: list[tuple[int, int]] = []
        agents = {"right": Watched(registry.create(right), seen), "left": registry.create(left)}
        hooks = MatchHooks(on_step=partial(_keep_score, scores))
        rules = GameRules(max_steps=max_steps, openings=TOURNAMENT)
        play_match(resolve(right), resolve(left), 1, seed, rules, agents=agents, hooks=hooks, first_game=game)
        rallies.append(longest_rally(seen, scores))
    return rallies


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--pairs", default="tracker:tracker,mpc:tracker,tracker:mpc", help="RIGHT:LEFT,...")
    parser.add_argument("--games", type=int, default=6, help="games of each pairing")
    parser.add_argument("--seed", type=int, default=902, help="the match seed (arena play --seed)")
    parser.add_argument(
        "--max-steps", type=int, default=DEFAULT_MAX_STEPS, help="the step cap (arena play --max-steps)"
    )
    args = parser.parse_args()
    print("| right vs left | game | longest rally (steps) | ball level | both paddles still | points before (R-L) "
          "| points after (R-L) | steps after |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|")
    for pair in args.pairs.split(","):
        right, left = pair.split(":")
        for game, rally in enumerate(watched_games(right, left, args.games, args.seed, args.max_steps), start=1):
            shares = f"{rally.level:.0%} | {rally.still:.0%}"
            points = f"{rally.before[0]}-{rally.before[1]} | {rally.after[0]}-{rally.after[1]}"
            print(f"| `{right}` vs `{left}` | {game} | {rally.steps} | {shares} | {points} | {rally.after_steps} |")


if __name__ == "__main__":
    main()
