"""Seat bias: does the seat decide a two-player game? Each player against itself, and each pairing from both
seats, under each timing of the arena (:mod:`arena.worlds.pong.two_player`), on the same seeded games.

* *A player against itself*: the right seat's game reward in each game (its points minus the left seat's).
  Equal players in a fair arena score 0 on average: the mean and its 95 % Student-t interval over the games.
* *A pairing A:B*: A plays ``--games`` games from the right against B, and the same games (the same seeds and
  openings, as ``arena play`` deals them for ``--seed``) from the left. A's seat gap in game ``i`` is its
  reward from the right minus its reward from the left in game ``i``: the paired mean and its interval.
  A fair arena gives a gap of 0 whatever the players' strengths.

The games run ``--workers`` at a time in processes. It prints a Markdown table.

    .venv/bin/python benchmarks/seat_bias.py [--self tracker,mpc,mprl,mprl-plus,dqn]
        [--pairs mpc:tracker,mpc:mprl,mprl:tracker,mprl-plus:mpc,dqn:mpc] [--games 12] [--points 5]
        [--max-steps 8000] [--seed 17] [--openings noop:30] [--timings fair,simultaneous] [--workers 2]
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

from agents.entrants import resolve
from agents.spec import split_specs
from tournaments.play.match import play_match
from tournaments.play.openings import TOURNAMENT
from tournaments.play.rules import GameRules
from tournaments.results.statistics import mean_ci95


@dataclass(frozen=True)
class Match:
    """``games`` games of ``right`` against ``left`` under ``timing``, as ``arena play`` plays them."""

    right: str
    left: str
    timing: str
    games: int
    seed: int
    points: int
    max_steps: int
    openings: str

    def right_rewards(self) -> list[int]:
        """The right seat's game reward in each game."""
        import torch  # the learned players' networks: one thread per process

        torch.set_num_threads(1)
        rules = GameRules(self.points, self.max_steps, self.openings, timing=self.timing)
        match = play_match(resolve(self.right), resolve(self.left), self.games, self.seed, rules)
        return [game.game_reward("right") for game in match.games]


def interval(values: list[float]) -> str:
    mean, half = mean_ci95(values)
    return f"{mean:+.2f}" if half is None else f"{mean:+.2f} [{mean - half:+.2f}, {mean + half:+.2f}]"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--self", dest="itself", default="tracker,mpc,mprl,mprl-plus,dqn", help="players vs themselves")
    parser.add_argument("--pairs", default="mpc:tracker,mpc:mprl,mprl:tracker,mprl-plus:mpc,dqn:mpc", help="A:B,...")
    parser.add_argument("--games", type=int, default=12, help="games per seat")
    parser.add_argument("--points", type=int, default=5, help="points that win a game")
    parser.add_argument("--max-steps", type=int, default=8000, help="step cap of a game")
    parser.add_argument("--seed", type=int, default=17, help="the match seed (arena play --seed)")
    parser.add_argument("--openings", default=TOURNAMENT, help="where games start (arena play --openings)")
    parser.add_argument("--timings", default="fair,simultaneous", help="the arena's timings to measure")
    parser.add_argument("--workers", type=int, default=2, help="games played at once")
    args = parser.parse_args()
    itself = split_specs(args.itself)
    pairs = [tuple(pair.split(":")) for pair in args.pairs.split(",") if pair]
    timings = args.timings.split(",")

    def match(right: str, left: str, timing: str) -> Match:
        return Match(right, left, timing, args.games, args.seed, args.points, args.max_steps, args.openings)

    matches = [match(player, player, timing) for timing in timings for player in itself]
    matches += [match(*seats, timing) for timing in timings for a, b in pairs for seats in ((a, b), (b, a))]
    with ProcessPoolExecutor(args.workers) as pool:
        rewards = dict(zip(matches, pool.map(Match.right_rewards, matches), strict=True))
    print(f"{args.games} games a seat, {args.points}-point games, --max-steps {args.max_steps}, --seed {args.seed}, "
          f"--openings {args.openings}; 95 % Student-t intervals over the games\n")  # fmt: skip
    if itself:
        print("| player vs itself | timing | right seat's mean game reward |")
        print("|---|---|---|")
        for player in itself:
            for timing in timings:
                print(f"| `{player}` | {timing} | {interval(rewards[match(player, player, timing)])} |")
        print()
    if pairs:
        print("| pairing A vs B | timing | A from the right | A from the left | A's seat gap (paired) |")
        print("|---|---|---|---|---|")
        for a, b in pairs:
            for timing in timings:
                right = rewards[match(a, b, timing)]
                left = [-reward for reward in rewards[match(b, a, timing)]]
                gaps = [r - x for r, x in zip(right, left, strict=True)]
                print(f"| `{a}` vs `{b}` | {timing} | {interval(right)} | {interval(left)} | {interval(gaps)} |")


if __name__ == "__main__":
    main()
