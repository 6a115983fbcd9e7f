"""The README's picture: one frame of a fair-arena game, ``mprl-plus`` (right, green) against ``mpc`` (left),
written as a PNG (``python scripts/readme_frame.py [OUT] [--step N]``)."""

from __future__ import annotations

import argparse
from pathlib import Path

import cv2
import numpy as np

from agents import registry
from tournaments.play.envs import make_pong_env
from tournaments.play.game import play_game
from tournaments.play.rules import DEFAULT_RULES


class Captured(Exception):
    """Raised by the frame callback once the frame is taken, to end the game there."""


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("out", nargs="?", type=Path, default=Path("docs/images/match.png"))
    parser.add_argument("--step", type=int, default=620, help="the agent step whose frame is taken")
    parser.add_argument("--seed", type=int, default=3)
    args = parser.parse_args()
    env = make_pong_env(DEFAULT_RULES, against_cpu=False, render=True)
    frames: list[np.ndarray] = []

    def on_frame(frame: np.ndarray) -> None:
        frames.append(frame)
        if len(frames) > args.step:
            raise Captured

    try:
        play_game(env, {"right": registry.create("mprl-plus"), "left": registry.create("mpc")}, args.seed, on_frame)
    except Captured:
        pass
    finally:
        env.close()
    frame = cv2.resize(frames[-1], None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(args.out), cv2.cvtColor(frame, cv2.COLOR_RGB2BGR))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
