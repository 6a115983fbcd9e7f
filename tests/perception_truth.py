"""The perception against the emulator's ground truth: RAM gives the ball at x = ram[49] - 48 px, y = ram[54] - 13
px of the 210x160 frame, in the 80x80 grid column x / 2 and row (y - 35) / 2. ``tests/test_perception.py``
holds the perception to it, and ``benchmarks/perception_accuracy.py`` reports it over a longer game."""

from __future__ import annotations

import numpy as np

from agents.scripted.random import RandomPlayer
from agents.scripted.tracker import TrackerPlayer
from arena.core.sides import SIDES
from arena.worlds.pong.perception import CROP_TOP, GRID, PongFeatures
from arena.worlds.pong.two_player import PongArena

RAM_BALL_X, RAM_BALL_Y = 49, 54


def ram_ball_grid(ram: np.ndarray) -> tuple[float, float]:
    """Ball (column, row) in 80x80 grid units from RAM."""
    return (int(ram[RAM_BALL_X]) - 48) / 2, (int(ram[RAM_BALL_Y]) - 13 - CROP_TOP) / 2


def ball_errors(steps: int, seed: int) -> dict[str, np.ndarray]:
    """Per-frame ball errors (grid units) of each side over ``steps`` steps of tracker vs random games."""
    env = PongArena(obs_type="dict")
    players = {"right": TrackerPlayer(), "left": RandomPlayer()}
    errors: dict[str, list[float]] = {side: [] for side in SIDES}
    observations, _ = env.reset(seed=seed)
    for index, player in enumerate(players.values()):
        player.reset(seed + index)
    for _ in range(steps):
        observations, _, terminations, truncations, _ = env.step(
            {side: player.act(observations[side]) for side, player in players.items()}
        )
        column, row = ram_ball_grid(env.ale.getRAM())
        for side in SIDES:
            seen = PongFeatures.from_array(observations[side]["features"])
            if seen.ball_visible and 0 <= column < GRID and 0 <= row < GRID:
                expected_x = GRID - 1 - column if side == "right" else column
                errors[side].append(max(abs(seen.ball_x - expected_x), abs(seen.ball_y - (GRID - 1 - row))))
        if any(terminations.values()) or any(truncations.values()):
            observations, _ = env.reset(seed=seed + 1)
    env.close()
    return {side: np.array(values) for side, values in errors.items()}
