"""Identify the paddle gain k of y(t+1) = y(t) + k·u(t) from the real emulator (arena/worlds/pong/paddle.py).

Usage: PYTHONPATH=$PWD python benchmarks/identify_paddle.py --steps 20000 --seed 0
"""

from __future__ import annotations

import argparse

from arena.worlds.pong.paddle import identify_gain, record_paddle


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=20_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    heights, controls = record_paddle(args.steps, args.seed)
    fit = identify_gain(heights, controls)
    finite = heights[heights == heights]
    print(f"perceived paddle y range: [{finite.min():.1f}, {finite.max():.1f}] over {args.steps} steps")
    print(
        f"linear model  dy = k*u:             k = {fit.k:.3f}  R^2 = {fit.r2:.3f}  RMS residual = "
        f"{fit.rms_residual:.2f} grid units  ({fit.samples} free-motion samples)"
    )
    print(
        f"inertial model dy' = a*dy + b*u:    a = {fit.inertia_a:.3f}  b = {fit.inertia_b:.3f}  "
        f"R^2 = {fit.inertia_r2:.3f}"
    )


if __name__ == "__main__":
    main()
