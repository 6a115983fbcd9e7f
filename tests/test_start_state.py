"""Seeded resets restore the emulator's start state instead of loading the ROM again
(:mod:`arena.worlds.pong.start_state`): the game after one is the game after a ROM-loading reset, on the
real emulator, and with sticky actions every seeded reset still loads the ROM. (The pinned results,
tests/test_pinned_results.py, check whole matches of many games.)"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from arena.worlds.pong.two_player import PongArena
from arena.worlds.pong.vs_cpu import PongVsCPU

STEPS = 300


def _own_reset(env: Any) -> str:
    """The attribute of the env's emulator wrapper whose ``reset`` loads the ROM on a seed."""
    return "_pong" if isinstance(env, PongArena) else "_ale_env"


def _count_own_resets(env: Any, monkeypatch: pytest.MonkeyPatch) -> list[int | None]:
    """The seeds the emulator wrapper's own reset is called with, from now on."""
    wrapper = getattr(env, _own_reset(env))
    calls: list[int | None] = []
    own = wrapper.reset

    def counted(seed: int | None = None, **kwargs: Any) -> Any:
        calls.append(seed)
        return own(seed=seed, **kwargs)

    monkeypatch.setattr(wrapper, "reset", counted)
    return calls


def _game(env: Any, seed: int, actions: np.ndarray) -> list[tuple[Any, ...]]:
    """The first features, then the RAM, features and rewards of every step of a game from ``reset(seed=seed)``."""
    observations, _ = env.reset(seed=seed)
    first = observations["right"] if isinstance(env, PongArena) else observations
    trace: list[tuple[Any, ...]] = [(first["features"].tobytes(),)]
    for right, left in actions:
        step = env.step({"right": int(right), "left": int(left)} if isinstance(env, PongArena) else int(right))
        observation = step[0]["right"] if isinstance(env, PongArena) else step[0]
        trace.append((env.ale.getRAM().tobytes(), observation["features"].tobytes(), str(step[1])))
    return trace


@pytest.mark.parametrize("make", [PongVsCPU, PongArena], ids=["vs_cpu", "two_player"])
def test_a_restoring_reset_starts_the_game_a_rom_loading_one_does(
    make: Callable[..., Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    actions = np.random.default_rng(0).integers(0, 3, (STEPS, 2))
    played = make(obs_type="dict", pixels=False)
    _game(played, 1, actions[::-1])  # a first game: the ROM is loaded, its start state saved
    own_resets = _count_own_resets(played, monkeypatch)
    restored = _game(played, 2, actions)
    assert own_resets == [None]  # the seeded reset did not load the ROM: it restored the start state
    fresh = make(obs_type="dict", pixels=False)
    own_resets = _count_own_resets(fresh, monkeypatch)
    loaded = _game(fresh, 2, actions)
    assert own_resets == [2]  # a new env's first seeded reset loads the ROM
    assert restored == loaded
    assert len({step[0] for step in loaded[1:]}) > STEPS // 2  # the game moves: the comparison is not of still frames


@pytest.mark.parametrize("make", [PongVsCPU, PongArena], ids=["vs_cpu", "two_player"])
def test_with_sticky_actions_every_seeded_reset_loads_the_rom(
    make: Callable[..., Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    env = make(obs_type="dict", pixels=False, repeat_action_probability=0.25)
    own_resets = _count_own_resets(env, monkeypatch)
    for seed in (1, 2, None, 3):
        env.reset(seed=seed)
    assert own_resets == [1, 2, None, 3]
