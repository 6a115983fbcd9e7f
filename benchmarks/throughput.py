"""Arena throughput against the raw emulator it wraps, measured side by side in one run.

* **arena**: `PongArena` with its default (fair) timing, the paper's perception, egocentric observations
  for both sides and the scripted ``tracker`` on both sides, made with the keyword arguments every command's
  env gets (:func:`~tournaments.play.envs.make_pong_env`, given :func:`~tournaments.play.envs.reads_pixels` of
  the players) but no points limit, and played through the same game loop, in the arena's turn order. The
  tracker reads only the features, so that env has no pixels: the perception reads the emulator's palette-index screen
  (``getScreen`` into a buffer it reuses, once for each player's view) and the RGB frame is never grabbed;
* **arena, pixels on**: the same game in the env a player reading pixels gets (the RGB frame grabbed for
  each player's view as well, the left player's mirror still built only if read);
* **arena, parallel step**: the same game through the arena's parallel ``step`` (both moves at once), which
  under the fair timing shows the left player a peek (one more emulated frame on a saved state, and the
  RGB frame grabbed before it): what an external parallel-API client pays;
* **arena, simultaneous**: the arena with ``timing="simultaneous"`` (pong_v3's timing; other games);
* **arena, features**: the arena run's moves replayed in its turn order through ``PongArena(obs_type="features")``
  with no players and no game loop: what a client reading the features (``Box(7)``) pays for the env;
* **raw ALE** (the target's baseline): the two-player ALE of pettingzoo.atari.pong_v3's emulator core
  replaying exactly the emulator actions of the arena run, frame by frame in the fair timing's schedule,
  through its Python wrapper: ``ale.act`` for each of the 4 frames of an agent step and one RGB screen grab
  per agent step, with no perception and no players. That is the emulator work of a pong_v3 step;
* **emulator floor**: the same frames through the calls the arena makes
  (:class:`~arena.worlds.pong.emulator.FrameCalls`) and the two palette screens the fair arena reads per
  step: the least emulator work an arena step can do. arena / floor is the arena's own overhead (the
  perception, the players, the game loop).

For context it also replays them through pong_v3's core ``step()`` (which grabs a frame on every emulator
frame) and through pong_v3's public ``parallel_env`` (the core behind PettingZoo's AEC conversion
wrappers). Target: arena / raw ALE ≥ 0.90, with ``obs_type="features"`` too. Rates are per wall-clock
second and per second of this process's CPU time (the steadier one on a shared machine). Variants are
interleaved, each round plays every one, and a ratio is taken within each round: its median over the rounds
is printed, with its range.

    .venv/bin/python benchmarks/throughput.py [--steps 6000] [--repeats 3]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from statistics import median
from typing import Any

import numpy as np
from pettingzoo.atari import pong_v3

from agents.scripted.tracker import TrackerPlayer
from arena.worlds.pong.actions import PLAIN_ACTIONS, STAY, emulator_action
from arena.worlds.pong.emulator import ROMS_DIR, FrameCalls
from arena.worlds.pong.two_player import PongArena
from tournaments.play.envs import reads_pixels
from tournaments.play.game import play_game

FRAME_SKIP = 4
Rates = tuple[float, float]  # agent steps per wall-clock second, per CPU second
Actions = list[dict[str, int]]  # the emulator actions of each agent step, keyed by pong_v3 agent
Moves = list[tuple[int, int]]  # the players' actions of each agent step, (right, left)


class Clock:
    """Wall-clock and process CPU time since creation."""

    def __init__(self) -> None:
        self.wall, self.cpu = time.perf_counter(), time.process_time()

    def rates(self, steps: int) -> Rates:
        return steps / (time.perf_counter() - self.wall), steps / (time.process_time() - self.cpu)


class RecordingTracker(TrackerPlayer):
    """The tracker, noting each of its actions and the emulator action the arena sends for it."""

    def __init__(self, log: list[int], moves: list[int]) -> None:
        super().__init__()
        self.log, self.moves = log, moves

    def act(self, observation: dict[str, Any]) -> int:
        action = super().act(observation)
        self.moves.append(action)
        self.log.append(emulator_action(action, serve=True, ball_in_play=observation["features"][4] >= 0.5))
        return action


class ParallelStep:
    """An arena seen through its parallel API only: the game loop then steps it with both moves at once."""

    def __init__(self, env: Any) -> None:
        self.env = env

    def reset(self, seed: int | None = None, options: dict | None = None) -> Any:
        return self.env.reset(seed=seed, options=options)

    def step(self, actions: dict[str, int]) -> Any:
        return self.env.step(actions)

    def close(self) -> None:
        self.env.close()


def arena(
    steps: int, pixels: bool | None = None, timing: str = "fair", parallel: bool = False
) -> tuple[Rates, Actions, Moves]:
    """One game (one reset) capped at ``steps``; no points limit can end it early. ``pixels``: the env's,
    by default what the game loop gives these players. The emulator actions and the players' actions of each
    agent step come back."""
    right, left, right_moves, left_moves = [], [], [], []
    agents = {"right": RecordingTracker(right, right_moves), "left": RecordingTracker(left, left_moves)}
    pixels = reads_pixels(agents.values()) if pixels is None else pixels
    env = PongArena(obs_type="dict", points_to_win=10**9, max_cycles=steps, pixels=pixels, timing=timing)
    clock = Clock()
    done = play_game(ParallelStep(env) if parallel else env, agents, seed=0).steps
    rates = clock.rates(done)
    env.close()
    actions = [{"first_0": a, "second_0": b} for a, b in zip(right, left, strict=True)]
    return rates, actions, list(zip(right_moves, left_moves, strict=True))


def features_arena(moves: Moves) -> Rates:
    """The fair arena of ``obs_type="features"`` played in turns with ``moves``, from the same seed: the same
    game as the arena run's (the features, which the serve follows, are the same), its rate."""
    env = PongArena(obs_type="features", points_to_win=10**9, max_cycles=len(moves))
    clock = Clock()
    env.start(seed=0)
    for right, left in moves:
        env.first_turn(right)
        env.second_turn(left)
    rates = clock.rates(len(moves))
    assert env.scoreboard.capped, "the replayed game ended before its moves did"
    env.close()
    return rates


def _core():
    return pong_v3.raw_env(auto_rom_install_path=ROMS_DIR, max_cycles=2**62).unwrapped


def fair_frames(actions: Actions) -> list[list[dict[str, int]]]:
    """Each agent step's emulator actions frame by frame in the fair timing: the right player's new move with
    the left's last one for the first frame, then both new moves."""
    frames, last_left = [], int(PLAIN_ACTIONS[STAY])  # a reset leaves both paddles still
    for step_actions in actions:
        first = {"first_0": step_actions["first_0"], "second_0": last_left}
        frames.append([first] + [step_actions] * (FRAME_SKIP - 1))
        last_left = step_actions["second_0"]
    return frames


def _replay(env, actions: Actions) -> Rates:
    """Reset ``env`` and step it through ``actions``, FRAME_SKIP frames each."""
    clock = Clock()
    env.reset(seed=0)
    for step_frames in fair_frames(actions):
        for frame_actions in step_frames:
            env.step(frame_actions)
    return clock.rates(len(actions))


def core_step(actions: Actions) -> Rates:
    return _replay(_core(), actions)


def public_parallel_env(actions: Actions) -> Rates:
    return _replay(pong_v3.parallel_env(auto_rom_install_path=ROMS_DIR, max_cycles=2**62), actions)


def emulator_floor(actions: Actions) -> Rates:
    core = _core()
    minimal = range(len(core.action_mapping))
    calls = FrameCalls(core.ale, {(a, b): core.action_mapping[[a, b]] for a in minimal for b in minimal})
    pairs = [[(a["first_0"], a["second_0"]) for a in frames] for frames in fair_frames(actions)]
    screen = np.zeros((210, 160), np.uint8)
    clock = Clock()
    core.reset(seed=0)
    for first, *others in pairs:
        calls.act(first)
        calls.screen(screen)  # the left player's view
        for moves in others:
            calls.act(moves)
        calls.screen(screen)  # the right player's
    return clock.rates(len(actions))


def raw_ale(actions: Actions) -> Rates:
    core = _core()
    mapping = core.action_mapping
    mapped = [[mapping[np.array([a["first_0"], a["second_0"]])] for a in frames] for frames in fair_frames(actions)]
    clock = Clock()
    core.reset(seed=0)
    for step_frames in mapped:
        for frame_actions in step_frames:
            core.ale.act(frame_actions)
        core.ale.getScreenRGB()
    return clock.rates(len(actions))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=6000, help="agent steps per measurement")
    parser.add_argument("--repeats", type=int, default=3, help="rounds of measurements")
    args = parser.parse_args()
    replays: dict[str, Callable[[Actions], Rates]] = {
        "raw ALE": raw_ale,
        "emulator floor": emulator_floor,
        "pong_v3 core step()": core_step,
        "pong_v3.parallel_env": public_parallel_env,
    }
    arenas = ["arena", "arena, pixels on", "arena, parallel step", "arena, simultaneous", "arena, features"]
    rounds: list[dict[str, Rates]] = []
    for _ in range(args.repeats):  # interleaved, so load changes hit every variant alike
        rates, actions, moves = arena(args.steps)
        with_pixels, same_actions, _ = arena(args.steps, pixels=True)
        assert same_actions == actions, "the arena's features differ with pixels on"
        measured = {"arena": rates, "arena, pixels on": with_pixels}
        measured["arena, parallel step"] = arena(args.steps, parallel=True)[0]
        measured["arena, simultaneous"] = arena(args.steps, timing="simultaneous")[0]
        measured["arena, features"] = features_arena(moves)
        measured |= {name: replay(actions) for name, replay in replays.items()}
        rounds.append(measured)
    for name in rounds[0]:
        walls, cpus = ([measured[name][i] for measured in rounds] for i in range(2))
        print(f"{name:>26}: {median(walls):7.0f} agent steps/s wall, {median(cpus):7.0f} per CPU second "
              f"(median of {len(rounds)} rounds, {FRAME_SKIP} frames each)")  # fmt: skip
    for baseline in ("raw ALE", "emulator floor"):
        for name in arenas:
            ratios = {i: [measured[name][i] / measured[baseline][i] for measured in rounds] for i in range(2)}
            target = "  (target >= 0.90)" if name in ("arena", "arena, features") and baseline == "raw ALE" else ""
            print(f"{name + ' / ' + baseline:>36}: {median(ratios[0]):.3f} wall "
                  f"[{min(ratios[0]):.3f}-{max(ratios[0]):.3f}], {median(ratios[1]):.3f} CPU time{target}")  # fmt: skip


if __name__ == "__main__":
    main()
