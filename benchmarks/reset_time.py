"""Seeded reset time of the Pong envs: the env's reset, which restores the emulator's start state
(:mod:`arena.worlds.pong.start_state`), against its emulator wrapper's own seeded reset (ale_py's
``AtariEnv.reset`` against the CPU, pong_v3's two-player emulator core for two players:
:class:`~arena.worlds.pong.emulator.TwoPlayerPong`), which loads the ROM. Interleaved, side by side in one
run; the median of each.

    .venv/bin/python benchmarks/reset_time.py [--resets 20]
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

from tournaments.play.envs import make_pong_env
from tournaments.play.rules import DEFAULT_RULES


def milliseconds(reset: Callable[..., object], seed: int) -> float:
    """How long ``reset(seed=seed)`` takes."""
    started = time.perf_counter()
    reset(seed=seed)
    return (time.perf_counter() - started) * 1e3


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--resets", type=int, default=20, help="resets of each kind per env")
    args = parser.parse_args()
    for opponent in ("cpu", "mpc"):
        env = make_pong_env(DEFAULT_RULES, opponent == "cpu", pixels=False)
        env.reset(seed=0)  # the first seeded reset loads the ROM and saves the start state
        arena = env.env if opponent == "cpu" else env  # PongVsCPU behind its single-player adapter, or PongArena
        wrapper = arena._ale_env if opponent == "cpu" else arena._pong
        restoring, loading = [], []
        for seed in range(1, args.resets + 1):
            restoring.append(milliseconds(env.reset, seed))
            loading.append(milliseconds(wrapper.reset, seed))
        name = "vs cpu (ale_py)" if opponent == "cpu" else "two players (pong_v3)"
        restored, loaded = statistics.median(restoring), statistics.median(loading)
        print(
            f"{name:<22} seeded reset {restored:6.1f} ms   loading the ROM {loaded:6.1f} ms   "
            f"ratio {loaded / restored:5.1f}"
        )


if __name__ == "__main__":
    main()
