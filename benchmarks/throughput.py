"""Arena throughput against the emulator it wraps, measured side by side in one run.

* **raw**: pettingzoo.atari.pong_v3's two-player emulator core (``ParallelAtariEnv``, the object the
  arena steps), 4 frames per agent step, fixed actions, no perception, no players;
* **arena**: :class:`arena.pong.PongArena` with the paper's perception, egocentric observations for both
  sides and the scripted ``tracker`` on both sides, through the same game loop every command uses.

For context it also prints pong_v3's public ``parallel_env`` (the core behind PettingZoo's AEC conversion
wrappers, which the arena bypasses) and the bare ALE (``ale.act`` only). Target: arena / raw ≥ 0.90.

    .venv/bin/python benchmarks/throughput.py [--steps 6000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from pettingzoo.atari import pong_v3

from agents.tracker import TrackerAgent
from arena.pong import ROMS_DIR, SERVING_ACTIONS, PongArena
from tournaments.match import play_game

FRAME_SKIP = 4
SERVE = {"first_0": int(SERVING_ACTIONS[1]), "second_0": int(SERVING_ACTIONS[2])}


def raw_core(steps: int) -> float:
    core = pong_v3.raw_env(auto_rom_install_path=ROMS_DIR, max_cycles=2**62).unwrapped
    started = time.perf_counter()
    core.reset(seed=0)
    for _ in range(steps):
        for _ in range(FRAME_SKIP):
            core.step(SERVE)
    return steps / (time.perf_counter() - started)


def public_parallel_env(steps: int) -> float:
    env = pong_v3.parallel_env(auto_rom_install_path=ROMS_DIR, max_cycles=2**62)
    env.reset(seed=0)
    started = time.perf_counter()
    for _ in range(steps):
        for _ in range(FRAME_SKIP):
            env.step(SERVE)
    return steps / (time.perf_counter() - started)


def bare_ale(steps: int) -> float:
    core = pong_v3.raw_env(auto_rom_install_path=ROMS_DIR, max_cycles=2**62).unwrapped
    core.reset(seed=0)
    actions = core.action_mapping[np.array([SERVE["first_0"], SERVE["second_0"]])]
    started = time.perf_counter()
    for _ in range(steps):
        for _ in range(FRAME_SKIP):
            core.ale.act(actions)
        core.ale.getScreenRGB()
    return steps / (time.perf_counter() - started)


def arena(steps: int) -> float:
    """One game (one reset, like raw) capped at ``steps``; no points limit can end it early."""
    env = PongArena(points_to_win=10**9, max_steps=steps)
    agents = {"right": TrackerAgent(), "left": TrackerAgent()}
    started = time.perf_counter()
    done = play_game(env, agents, seed=0).steps
    return done / (time.perf_counter() - started)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=6000, help="agent steps per measurement")
    parser.add_argument("--repeats", type=int, default=3, help="rounds of measurements (the best of each is kept)")
    args = parser.parse_args()
    results: dict[str, float] = {}
    for _ in range(args.repeats):  # interleaved, so load changes hit every variant alike
        for name, measure in (
            ("raw", raw_core),
            ("arena", arena),
            ("pong_v3.parallel_env", public_parallel_env),
            ("bare ALE", bare_ale),
        ):
            results[name] = max(results.get(name, 0.0), measure(args.steps))
    for name, rate in results.items():
        print(f"{name:>22}: {rate:8.0f} agent steps/s ({rate * FRAME_SKIP:8.0f} frames/s)")
    print(f"{'arena / raw':>22}: {results['arena'] / results['raw']:.3f}  (target >= 0.90)")


if __name__ == "__main__":
    main()
