"""DQN training throughput: env steps per second, updates included, of the trainer playing one game at a time
(today's loop, ``--envs 1``: one forward pass and one replay-buffer add per env step) against its batched
loop (``--envs N``: N games at once, one forward pass and one ``extend`` per batch step), side by side.

Every variant is the same run but for ``envs``: the default dqn network and hyper-parameters (one update of
128 transitions every 4 env steps summed over the games, so the same update-to-data ratio), against the
Atari CPU in games to 21, the same seed, through the one trainer (``train``), one torch thread. The clock
starts at the learner's first update (its ``learning_starts``-th env step) and stops when the run ends: it
times everything a training step costs (env step, perception, acting, replay, updates, game resets).
Rates are per wall-clock second and per second of this process's CPU time (the steadier one on a shared
machine). The variants are interleaved; each round prints its ratios batched ÷ one at a time, and the best
round of each variant is kept for the summary.

    .venv/bin/python benchmarks/dqn_throughput.py [--steps 12000] [--envs 4 8] [--repeats 2]
"""

from __future__ import annotations

import argparse
import time

import torch

from tournaments.competitions.training import train, training_config

Rates = tuple[float, float]  # env steps per wall-clock second, per CPU second


def measure(envs: int, steps: int, warmup: int, seed: int) -> Rates:
    """One training run of ``steps`` env steps (the last games finished) with ``envs`` games at once; its
    rates from the first update to the end."""
    config = training_config(f"dqn(learning_starts={warmup})", "cpu", None, steps, seed, envs=envs)
    played = 0
    start: tuple[float, float] | None = None

    def on_step(_: dict) -> None:
        nonlocal played, start
        played += 1
        if played == warmup:
            start = time.perf_counter(), time.process_time()

    run = train(config, on_step=on_step)
    assert start is not None, "the run ended before its first update"
    timed = run.steps - warmup
    return timed / (time.perf_counter() - start[0]), timed / (time.process_time() - start[1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=12_000, help="env steps per run (games finish past it)")
    parser.add_argument("--warmup", type=int, default=1_000, help="env steps before the first update")
    parser.add_argument("--envs", type=int, nargs="+", default=[4, 8], help="batched variants: games at once")
    parser.add_argument("--repeats", type=int, default=2, help="interleaved rounds")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    variants = [1, *args.envs]
    best: dict[int, Rates] = {}
    print(f"dqn vs cpu, {args.steps} env steps per run, timed from the first update (step {args.warmup})")
    for round_ in range(1, args.repeats + 1):
        rates = {envs: measure(envs, args.steps, args.warmup, args.seed) for envs in variants}
        for envs, (wall, cpu) in rates.items():
            best[envs] = max(best.get(envs, (0.0, 0.0)), (wall, cpu), key=lambda rate: rate[1])
            ratio = "" if envs == 1 else f"   ratio {wall / rates[1][0]:.2f} wall, {cpu / rates[1][1]:.2f} cpu"
            print(f"round {round_}  envs={envs:<3} {wall:7.0f} steps/s wall {cpu:7.0f} steps/s cpu{ratio}", flush=True)
    print("best rounds (batched ÷ one at a time):")
    for envs, (wall, cpu) in best.items():
        ratio = "" if envs == 1 else f"   ratio {wall / best[1][0]:.2f} wall, {cpu / best[1][1]:.2f} cpu"
        print(f"  envs={envs:<3} {wall:7.0f} steps/s wall {cpu:7.0f} steps/s cpu{ratio}")


if __name__ == "__main__":
    main()
