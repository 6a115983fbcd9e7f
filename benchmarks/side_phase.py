"""Which emulator frames move each paddle of two-player Pong, the fact the arena's timings are built on
(:mod:`arena.worlds.pong.two_player`).

From a reset, both paddles are told "up" from one emulator frame on; the frames on which each paddle's RAM
position byte (right ``ram[51]``, left ``ram[50]``) changes are printed. A paddle moves only on frames of its
own parity, on the input of the frame before: the right paddle on odd frames, the left on even ones. Under
the simultaneous timing a step's move therefore reaches the left paddle a frame later than the right one;
under the fair timing the left player decides a frame later. ``benchmarks/seat_bias.py`` measures what
either does to games.

    .venv/bin/python benchmarks/side_phase.py
"""

from __future__ import annotations

import argparse

from arena.worlds.pong.actions import PLAIN_ACTIONS, UP
from arena.worlds.pong.two_player import NOOPS, PongArena

RAM_Y = {"right": 51, "left": 50}  # each paddle's vertical position byte


def moving_frames(frames: int = 12, start: int = 3) -> dict[str, list[int]]:
    """The emulator frames (counted from the reset) on which each paddle's RAM position changes, both told
    "up" from frame ``start`` on."""
    env = PongArena(obs_type="dict", pixels=False, serve=False)
    env.reset(seed=0)
    up = env._pong.moves[PLAIN_ACTIONS[UP], PLAIN_ACTIONS[UP]]
    moved: dict[str, list[int]] = {side: [] for side in RAM_Y}
    last = {side: int(env.ale.getRAM()[index]) for side, index in RAM_Y.items()}
    for frame in range(frames):
        env.ale.act(up if frame >= start else env._pong.moves[NOOPS])
        ram = env.ale.getRAM()
        for side, index in RAM_Y.items():
            if int(ram[index]) != last[side]:
                moved[side].append(frame)
            last[side] = int(ram[index])
    env.close()
    return moved


def main() -> None:
    argparse.ArgumentParser(description=__doc__.split("\n\n")[0]).parse_args()
    for side, frames in moving_frames().items():
        print(f"{side:>5} paddle moves on frames {frames} (told 'up' from frame 3)")


if __name__ == "__main__":
    main()
