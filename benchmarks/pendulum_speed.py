"""Cart-pendulum env throughput on one core, without rendering (issue 6's target: ≥ 50 000 steps/s).

* **env**: :class:`arena.worlds.pendulum.env.CartPendulum` stepped directly, a fixed cycle of actions (falls and
  their resets included), resetting at each truncation;
* **gym.make**: the same through ``gymnasium.make("arena/CartPendulum-v0")`` (with Gymnasium's
  order-enforcing and passive-checker wrappers), for context.

Best of ``--repeats`` runs of ``--steps`` steps each.

    .venv/bin/python benchmarks/pendulum_speed.py [--steps 200000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym

from arena.worlds.pendulum.env import ENV_ID, CartPendulum

TARGET = 50_000


def steps_per_second(env: gym.Env, steps: int) -> float:
    actions = [2, 3, 2, 1, 2, 4, 0, 2]
    env.reset(seed=0)
    started = time.perf_counter()
    for step in range(steps):
        _, _, terminated, truncated, _ = env.step(actions[step % len(actions)])
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - started)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=200_000)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    raw = max(steps_per_second(CartPendulum(), args.steps) for _ in range(args.repeats))
    made = max(steps_per_second(gym.make(ENV_ID), args.steps) for _ in range(args.repeats))
    print(f"CartPendulum                    {raw:10,.0f} steps/s")
    print(f"gym.make({ENV_ID}) {made:10,.0f} steps/s")
    print(f"target ≥ {TARGET:,} steps/s (env): {'PASS' if raw >= TARGET else 'FAIL'}")


if __name__ == "__main__":
    main()
