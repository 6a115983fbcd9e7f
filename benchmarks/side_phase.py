"""Why the right paddle wins between equal players: two-player Pong moves the paddles on alternate emulator
frames, so the arena's 4-frame step gives the two sides different delays.

1. *Which frames move each paddle.* From a reset, both paddles are told "up" from one emulator frame on;
   the frames on which each paddle's RAM position byte (right ``ram[51]``, left ``ram[50]``) changes are
   printed. A paddle moves only on frames of its own parity, on the input of the frame before.
2. *What that does to a game.* A symmetric pair (the same player on both sides, ``tracker`` by default)
   plays the same seeded games twice: in the arena as it is, and with one extra emulator frame (both
   paddles still) after each reset, which swaps the two paddles' frame parities within every step. The
   mean game reward of the right side is printed for each; equal players would score 0 in a fair game.

    .venv/bin/python benchmarks/side_phase.py [--player tracker] [--games 4]
"""

from __future__ import annotations

import argparse
from typing import Any

from agents import registry
from arena.worlds.pong.actions import PLAIN_ACTIONS, UP
from arena.worlds.pong.two_player import NOOPS, PongArena
from tournaments.play.game import play_game

RAM_Y = {"right": 51, "left": 50}  # each paddle's vertical position byte


class OneFrameLater(PongArena):
    """The arena with every game's steps started one emulator frame later (both paddles still for it)."""

    def reset(self, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[dict, dict]:
        observations, infos = super().reset(seed=seed, options=options)
        self.ale.act(self._ale_actions[NOOPS])
        return observations, infos


def moving_frames(frames: int = 12, start: int = 3) -> dict[str, list[int]]:
    """The emulator frames (counted from the reset) on which each paddle's RAM position changes, both told
    "up" from frame ``start`` on."""
    env = PongArena(pixels=False, serve=False)
    env.reset(seed=0)
    up = env._ale_actions[PLAIN_ACTIONS[UP], PLAIN_ACTIONS[UP]]
    moved: dict[str, list[int]] = {side: [] for side in RAM_Y}
    last = {side: int(env.ale.getRAM()[index]) for side, index in RAM_Y.items()}
    for frame in range(frames):
        env.ale.act(up if frame >= start else env._ale_actions[NOOPS])
        ram = env.ale.getRAM()
        for side, index in RAM_Y.items():
            if int(ram[index]) != last[side]:
                moved[side].append(frame)
            last[side] = int(ram[index])
    env.close()
    return moved


def mean_right_reward(env_type: type[PongArena], player: str, games: int) -> list[float]:
    """The right side's game reward in games 0..games-1 (seeded 0..games-1) of ``player`` against itself."""
    rewards = []
    for seed in range(games):
        env = env_type(pixels=False)
        agents = {side: registry.create(player) for side in ("right", "left")}
        rewards.append(play_game(env, agents, seed).rewards["right"])
        env.close()
    return rewards


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--player", default="tracker", help="the player on both sides")
    parser.add_argument("--games", type=int, default=4, help="seeded games per phase")
    args = parser.parse_args()
    for side, frames in moving_frames().items():
        print(f"{side:>5} paddle moves on frames {frames} (told 'up' from frame 3)")
    for label, env_type in (("the arena", PongArena), ("one frame later", OneFrameLater)):
        rewards = mean_right_reward(env_type, args.player, args.games)
        print(f"{args.player} vs {args.player}, {label:<15}: right side {sum(rewards) / len(rewards):+.2f} "
              f"per game ({', '.join(f'{reward:+.0f}' for reward in rewards)})")  # fmt: skip


if __name__ == "__main__":
    main()
