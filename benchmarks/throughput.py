"""Arena throughput against the raw emulator it wraps, measured side by side in one run.

* **arena**: `PongArena` with the paper's perception, egocentric observations for both
  sides and the scripted ``tracker`` on both sides, made as every command makes its env
  (:func:`~tournaments.play.envs.make_pong_env` given :func:`~tournaments.play.envs.reads_pixels` of the
  players) and played through the same game loop. The tracker reads only the features, so that env has
  no pixels: the perception reads the emulator's palette-index screen (``getScreen`` into a buffer it
  reuses) and the RGB frame is never grabbed;
* **arena, pixels on**: the same game in the env a player reading pixels gets (the RGB frame grabbed
  every step as well, the left player's mirror still built only if read);
* **raw ALE**: the two-player ALE of pettingzoo.atari.pong_v3's emulator core (the object the arena
  steps) replaying exactly the emulator actions of the arena run: ``ale.act`` for each of the 4 frames
  of an agent step and one RGB screen grab per agent step, with no perception and no players. That is
  the emulator work of a pong_v3 step (and of the arena with pixels on), so the ratio is the arena's
  overhead; the arena without pixels grabs the cheaper palette screen instead, which the ratio credits it
  with.

For context it also replays them through pong_v3's core ``step()`` (which grabs a frame on every emulator
frame: the arena stepped it this way before) and through pong_v3's public ``parallel_env`` (the core
behind PettingZoo's AEC conversion wrappers). Target: arena / raw ALE ≥ 0.90. Rates are per wall-clock
second and per second of this process's CPU time (the steadier one on a shared machine). Variants are
interleaved; the best round of each is kept.

    .venv/bin/python benchmarks/throughput.py [--steps 6000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from typing import Any

import numpy as np
from pettingzoo.atari import pong_v3

from agents.scripted.tracker import TrackerPlayer
from arena.worlds.pong.actions import emulator_action
from arena.worlds.pong.two_player import ROMS_DIR
from tournaments.play.envs import make_pong_env, reads_pixels
from tournaments.play.game import play_game

FRAME_SKIP = 4
Rates = tuple[float, float]  # agent steps per wall-clock second, per CPU second
Actions = list[dict[str, int]]  # the emulator actions of each agent step, keyed by pong_v3 agent


class Clock:
    """Wall-clock and process CPU time since creation."""

    def __init__(self) -> None:
        self.wall, self.cpu = time.perf_counter(), time.process_time()

    def rates(self, steps: int) -> Rates:
        return steps / (time.perf_counter() - self.wall), steps / (time.process_time() - self.cpu)


class RecordingTracker(TrackerPlayer):
    """The tracker, noting the emulator action the arena sends for each of its actions."""

    def __init__(self, log: list[int]) -> None:
        super().__init__()
        self.log = log

    def act(self, observation: dict[str, Any]) -> int:
        action = super().act(observation)
        self.log.append(emulator_action(action, serve=True, ball_in_play=observation["features"][4] >= 0.5))
        return action


def arena(steps: int, pixels: bool | None = None) -> tuple[Rates, Actions]:
    """One game (one reset) capped at ``steps``; no points limit can end it early. ``pixels``: the env's,
    by default what the game loop gives these players."""
    right, left = [], []
    agents = {"right": RecordingTracker(right), "left": RecordingTracker(left)}
    pixels = reads_pixels(agents.values()) if pixels is None else pixels
    env = make_pong_env("tracker", "tracker", points_to_win=10**9, max_steps=steps, pixels=pixels)
    clock = Clock()
    done = play_game(env, agents, seed=0).steps
    rates = clock.rates(done)
    env.close()
    return rates, [{"first_0": a, "second_0": b} for a, b in zip(right, left, strict=True)]


def _core():
    return pong_v3.raw_env(auto_rom_install_path=ROMS_DIR, max_cycles=2**62).unwrapped


def _replay(env, actions: Actions) -> Rates:
    """Reset ``env`` and step it through ``actions``, FRAME_SKIP frames each."""
    clock = Clock()
    env.reset(seed=0)
    for step_actions in actions:
        for _ in range(FRAME_SKIP):
            env.step(step_actions)
    return clock.rates(len(actions))


def core_step(actions: Actions) -> Rates:
    return _replay(_core(), actions)


def public_parallel_env(actions: Actions) -> Rates:
    return _replay(pong_v3.parallel_env(auto_rom_install_path=ROMS_DIR, max_cycles=2**62), actions)


def raw_ale(actions: Actions) -> Rates:
    core = _core()
    mapped = [core.action_mapping[np.array([a["first_0"], a["second_0"]])] for a in actions]
    clock = Clock()
    core.reset(seed=0)
    for step_actions in mapped:
        for _ in range(FRAME_SKIP):
            core.ale.act(step_actions)
        core.ale.getScreenRGB()
    return clock.rates(len(actions))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=6000, help="agent steps per measurement")
    parser.add_argument("--repeats", type=int, default=3, help="rounds of measurements (the best of each is kept)")
    args = parser.parse_args()
    replays: dict[str, Callable[[Actions], Rates]] = {
        "raw ALE": raw_ale,
        "pong_v3 core step()": core_step,
        "pong_v3.parallel_env": public_parallel_env,
    }
    best: dict[str, Rates] = dict.fromkeys(["arena", "arena, pixels on", *replays], (0.0, 0.0))
    for _ in range(args.repeats):  # interleaved, so load changes hit every variant alike
        rates, actions = arena(args.steps)
        with_pixels, same_actions = arena(args.steps, pixels=True)
        assert same_actions == actions, "the arena's features differ with pixels on"
        measured = {"arena": rates, "arena, pixels on": with_pixels}
        measured |= {name: replay(actions) for name, replay in replays.items()}
        for name, (wall, cpu) in measured.items():
            best[name] = (max(best[name][0], wall), max(best[name][1], cpu))
    for name, (wall, cpu) in best.items():
        print(f"{name:>26}: {wall:7.0f} agent steps/s wall, {cpu:7.0f} per CPU second ({FRAME_SKIP} frames each)")
    for name in ("arena", "arena, pixels on"):
        wall_ratio, cpu_ratio = (best[name][i] / best["raw ALE"][i] for i in range(2))
        target = "  (target >= 0.90)" if name == "arena" else ""
        print(f"{name + ' / raw ALE':>26}: {wall_ratio:.3f} wall, {cpu_ratio:.3f} CPU time{target}")
        wall_us, cpu_us = (1e6 / best[name][i] - 1e6 / best["raw ALE"][i] for i in range(2))
        print(f"{name + ' overhead':>26}: {wall_us:7.1f} µs wall, {cpu_us:7.1f} µs CPU time per agent step")


if __name__ == "__main__":
    main()
