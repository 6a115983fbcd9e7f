"""How close the paper's perception is to the emulator's ground truth (RAM), for both players.

RAM gives the ball at x = ram[49] - 48 px, y = ram[54] - 13 px of the 210x160 frame; in the 80x80
grid that is column x / 2 and row (y - 35) / 2. The error of a frame is the larger of the two axis
errors, in grid units, in the player's egocentric frame. Target (issue 2): ≥ 95 % of the frames with the
ball on screen within 1 grid unit, on both sides.

    .venv/bin/python -m benchmarks.perception_accuracy [--steps 20000] [--seed 0]

Run from the repository root: the ground truth is ``tests/perception_truth.py``'s, which the tests hold too.
"""

from __future__ import annotations

import argparse

import numpy as np

from tests.perception_truth import ball_errors


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=20000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    for side, errors in ball_errors(args.steps, args.seed).items():
        print(
            f"{side:>5}: {errors.size} frames with the ball, within 1 unit {np.mean(errors <= 1):.2%}, "
            f"mean error {errors.mean():.3f}, max {errors.max():.1f} (target >= 95 % within 1)"
        )


if __name__ == "__main__":
    main()
