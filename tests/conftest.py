"""Shared fixtures: real emulator envs, closed after each test."""

from __future__ import annotations

import pytest

from arena.worlds.pong.two_player import PongArena
from arena.worlds.pong.vs_cpu import PongVsCPU


@pytest.fixture
def arena_env():
    env = PongArena()
    yield env
    env.close()


@pytest.fixture
def cpu_env():
    env = PongVsCPU()
    yield env
    env.close()
