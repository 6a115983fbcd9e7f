"""Shared fixtures: real emulator envs, closed after each test; one torch thread for a module's tests."""

from __future__ import annotations

from collections.abc import Iterator

import pytest
import torch

from arena.worlds.pong.two_player import PongArena
from arena.worlds.pong.vs_cpu import PongVsCPU


@pytest.fixture
def arena_env():
    env = PongArena(obs_type="dict")
    yield env
    env.close()


@pytest.fixture
def cpu_env():
    env = PongVsCPU(obs_type="dict")
    yield env
    env.close()


@pytest.fixture(scope="module")
def one_torch_thread() -> Iterator[None]:
    """One intra-op thread, as the training command uses (small networks on a shared CPU run fastest), for
    the module's tests (``pytestmark = pytest.mark.usefixtures("one_torch_thread")``)."""
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
