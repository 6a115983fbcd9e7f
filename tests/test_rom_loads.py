"""A Pong arena loads the ROM once for its creation and first seeded reset
(:class:`~arena.worlds.pong.emulator.TwoPlayerPong`), on the real two-player ALE, and the game it starts is
``pong_v3``'s game from the same seed."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from multi_agent_ale_py.ale_python_interface import ALEInterface
from pettingzoo.atari import pong_v3

from arena import pong_v0
from arena.worlds.pong.emulator import ROMS_DIR
from arena.worlds.pong.two_player import PongArena

FRAMES = 400


def _count_rom_loads(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """The ROMs every ALE loads from now on."""
    loads: list[str] = []
    load = ALEInterface.loadROM

    def counted(ale: ALEInterface, rom: str) -> None:
        loads.append(rom)
        load(ale, rom)

    monkeypatch.setattr(ALEInterface, "loadROM", counted)
    return loads


@pytest.mark.parametrize(
    "make", [PongArena, pong_v0.parallel_env, pong_v0.env, pong_v0.raw_env], ids=["arena", "parallel", "aec", "raw"]
)
def test_creating_an_env_and_its_first_seeded_reset_load_the_rom_once(
    make: Callable[..., Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    loads = _count_rom_loads(monkeypatch)
    env = make(obs_type="features")
    env.reset(seed=0)
    assert len(loads) == 1
    env.reset(seed=1)  # a later seeded reset restores the start state (arena.worlds.pong.start_state)
    assert len(loads) == 1


def test_an_unseeded_first_reset_loads_the_rom_once(monkeypatch: pytest.MonkeyPatch) -> None:
    loads = _count_rom_loads(monkeypatch)
    PongArena(obs_type="features").reset()
    assert len(loads) == 1


def test_an_env_never_reset_refuses_play_instead_of_crashing() -> None:
    arena = PongArena(obs_type="features")
    for play in (arena.clone_state, lambda: arena.step({"right": 0, "left": 0})):
        with pytest.raises(RuntimeError, match="once reset"):
            play()
    state = arena.state()  # the blank frame of an env never reset, as the arena's screen starts
    assert not state.any()


@pytest.mark.parametrize("repeat_action_probability", [0.0, 0.25])
def test_the_first_game_is_pong_v3s_game_from_the_same_seed(repeat_action_probability: float) -> None:
    moves = np.random.default_rng(0).integers(0, 6, (FRAMES, 2))
    arena = PongArena(  # simultaneously timed: no peek (emulated and restored) into the first frame
        obs_type="features", repeat_action_probability=repeat_action_probability, timing="simultaneous"
    )
    arena.reset(seed=7)
    pong = pong_v3.raw_env(auto_rom_install_path=ROMS_DIR).unwrapped
    pong.ale.setFloat("repeat_action_probability", repeat_action_probability)
    pong.reset(seed=7)
    games = []
    for ale, mapping in ((arena.ale, arena._pong.action_mapping), (pong.ale, pong.action_mapping)):
        rams = [ale.getRAM().copy()]
        for right, left in moves:
            ale.act(mapping[[right, left]])
            rams.append(ale.getRAM().copy())
        games.append(np.array(rams))
    np.testing.assert_array_equal(games[0], games[1])
    assert len({ram.tobytes() for ram in games[0]}) > FRAMES // 2  # the game moves
