"""DQN training throughput: env steps per second, updates included, of the trainer playing one game at a time
(today's loop, ``--envs 1``: one forward pass and one replay-buffer add per env step) against its batched
loop (``--envs N``: N games at once, one forward pass and one ``extend`` per batch step), side by side, the
batched loop both with its envs in this process (``envs=N``) and in a worker process (``envs=N worker``:
two halves of the games taking turns, one half's envs stepping on another core while the learner learns
from the other half's last step and acts for it).

Every variant is the same run but for how its games are played: the default dqn network and
hyper-parameters (one update of 128 transitions every 4 env steps summed over the games, so the same
update-to-data ratio), against the Atari CPU in games to 21 (or with ``--vs POOL`` a league: the pool,
e.g. ``mpc,mprl,tracker,self``, from both seats, drawn by pfsp), the same seed, through the one trainer
(``train``), one torch thread. The clock starts at the learner's first update (its ``learning_starts``-th
env step) and stops when the run ends: it times everything a training step costs (env step, perception,
acting, replay, updates, game resets). Rates are per wall-clock second and per CPU second of this process
and of its env worker, if any (read from Linux's ``/proc`` at the first update, and from the worker's
resource usage once it has ended): the steadier rate on a shared machine, and for the worker variant the
cost of its steps on both cores, where its wall rate is what overlapping them gains. The variants are
interleaved; each round prints its ratios to one game at a time, and the summary gives each variant's best
wall rate and best CPU rate over the rounds and the median of its rounds' wall ratios (the machine's speed
drifts over minutes, so a ratio within a round is the fairer figure). The worker variant needs a second
core to itself: where another process keeps it busy, every hand-over between the two processes waits for a
time slice and the variant runs slower than the batch in this process (its CPU rate still tells what the
steps cost).

    .venv/bin/python benchmarks/dqn_throughput.py [--steps 12000] [--envs 8 16] [--repeats 2] [--vs POOL]
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import resource
import statistics
import time
from pathlib import Path

import torch

from tournaments.competitions.training.config import training_config
from tournaments.competitions.training.loop import train

Rates = tuple[float, float]  # env steps per wall-clock second, per CPU second
Variant = tuple[int, bool]  # games at once, whether their envs step in a worker process


def running_children_cpu_s() -> float:
    """The CPU seconds this process's running child processes (the env worker) have used so far."""
    ticks = os.sysconf("SC_CLK_TCK")
    used = 0.0
    for child in multiprocessing.active_children():
        fields = Path(f"/proc/{child.pid}/stat").read_text().rpartition(")")[2].split()
        used += (int(fields[11]) + int(fields[12])) / ticks  # utime and stime, the stat's 14th and 15th
    return used


def ended_children_cpu_s() -> float:
    """The CPU seconds of this process's child processes that have ended and been waited for."""
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def measure(variant: Variant, vs: str, steps: int, warmup: int, seed: int) -> Rates:
    """One training run of ``steps`` env steps (the last games finished) against ``vs`` as ``variant``
    plays them; its rates from the first update to the end."""
    envs, env_process = variant
    league = {"sides": "both", "sampling": "pfsp"} if vs != "cpu" else {}
    config = training_config(
        f"dqn(learning_starts={warmup})", vs, None, steps, seed, envs=envs, env_process=env_process, **league
    )
    played = 0
    start: tuple[float, float] | None = None  # the clocks at the first update: wall, CPU of this run's processes
    ended_before = ended_children_cpu_s()

    def on_step(_: dict) -> None:
        nonlocal played, start
        played += 1
        if played == warmup:
            start = time.perf_counter(), time.process_time() + running_children_cpu_s()

    run = train(config, on_step=on_step)
    wall, cpu = time.perf_counter(), time.process_time() + ended_children_cpu_s() - ended_before  # its worker ended
    assert start is not None, "the run ended before its first update"
    timed = run.steps - warmup
    return timed / (wall - start[0]), timed / (cpu - start[1])


def label(variant: Variant) -> str:
    envs, env_process = variant
    return f"envs={envs}{' worker' if env_process else ''}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--steps", type=int, default=12_000, help="env steps per run (games finish past it)")
    parser.add_argument("--warmup", type=int, default=1_000, help="env steps before the first update")
    parser.add_argument("--envs", type=int, nargs="+", default=[8, 16], help="batched variants: games at once")
    parser.add_argument("--repeats", type=int, default=2, help="interleaved rounds")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--vs", default="cpu", help="cpu, or a league's pool (both seats, pfsp): mpc,mprl,tracker,self")
    args = parser.parse_args()
    torch.set_num_threads(1)
    one: Variant = (1, False)
    variants = [one, *((envs, env_process) for envs in args.envs for env_process in (False, True))]
    best: dict[Variant, Rates] = {}
    wall_ratios: dict[Variant, list[float]] = {variant: [] for variant in variants}

    def ratios(variant: Variant, rates: dict[Variant, Rates]) -> str:
        (wall, cpu), (one_wall, one_cpu) = rates[variant], rates[one]
        return "" if variant == one else f"   ratio {wall / one_wall:.2f} wall, {cpu / one_cpu:.2f} cpu"

    print(f"dqn vs {args.vs}, {args.steps} env steps per run, timed from the first update (step {args.warmup})")
    for round_ in range(1, args.repeats + 1):
        rates = {variant: measure(variant, args.vs, args.steps, args.warmup, args.seed) for variant in variants}
        for variant, (wall, cpu) in rates.items():
            walls, cpus = best.get(variant, (0.0, 0.0))
            best[variant] = max(walls, wall), max(cpus, cpu)
            wall_ratios[variant].append(wall / rates[one][0])
            print(
                f"round {round_}  {label(variant):<14} {wall:7.0f} steps/s wall {cpu:7.0f} steps/s cpu"
                f"{ratios(variant, rates)}",
                flush=True,
            )
    print("best of the rounds (÷ one at a time):")
    for variant, (wall, cpu) in best.items():
        median = "" if variant == one else f"   median round ratio {statistics.median(wall_ratios[variant]):.2f} wall"
        print(f"  {label(variant):<14} {wall:7.0f} steps/s wall {cpu:7.0f} steps/s cpu{ratios(variant, best)}{median}")


if __name__ == "__main__":
    main()
