"""Shared fixtures: real emulator envs, closed after each test; one torch thread for a module's tests; one
finished tournament's results file for the tests that read it; the line that says the browser tests were skipped."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
import torch


def pytest_configure(config: pytest.Config) -> None:
    """pytest-xdist's workers start with ``COLUMNS=80`` in their environment, and a Rich console fixes its
    width to ``COLUMNS`` when it is made: the CLI's consoles, made once at import, would ignore the width a
    test gives its command. Without it they read ``COLUMNS`` at each print, as in a plain run. (The CLI is
    first imported after this, by the test modules; this file's fixtures import it when they run.)"""
    os.environ.pop("COLUMNS", None)


@pytest.fixture
def arena_env():
    from arena.worlds.pong.two_player import PongArena

    env = PongArena(obs_type="dict")
    yield env
    env.close()


@pytest.fixture
def cpu_env():
    from arena.worlds.pong.vs_cpu import PongVsCPU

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


@pytest.fixture(scope="session")
def results_db(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A finished tournament of three players (a pair with cpu too), read by the tests that take it; a test
    that changes it changes a copy (:func:`tests.helpers.copy_of`)."""
    from tests.helpers import ONE_QUICK_GAME, arena

    db = tmp_path_factory.mktemp("results") / "t.db"
    result = arena("tournament", "--agents", "tracker,random,cpu", *ONE_QUICK_GAME, "--db", db)
    assert result.exit_code == 0, result.output
    return db


# The tests that start Ray mark themselves ``xdist_group("ray")`` and play one after another in one
# pytest-xdist worker (`make test` runs --dist loadgroup): a Ray started by one of them is found by another's
# lookup of a running cluster. The slow tests mark themselves ``slow`` (a file's ``pytestmark``, or one
# test's decorator): `make test-fast` leaves them out.


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    """One visible line, even with ``-q``, where the browser tests cannot run (``.ci/run`` installs Chromium
    where it is missing)."""
    from tests.browser import missing_browser

    missing = missing_browser()
    if missing is not None:
        terminalreporter.write_line(f"browser tests skipped: {missing}", yellow=True)
