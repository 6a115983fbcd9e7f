"""The execution backends on real matches: a failing match is recorded and the rest go on; Ray gives
the same store as the local process pool."""

from __future__ import annotations

import importlib.util
import socket

import pytest

from tournaments.competitions.executors import BackendError, LocalExecutor, RayExecutor, make_executor
from tournaments.competitions.roundrobin import run_tournament
from tournaments.competitions.schedule import TournamentConfig, schedule
from tournaments.results.store import ResultStore

# random(actions=7) passes every check before the tournament, then plays an action Pong does not have.
CONFIG = TournamentConfig(
    ("random(actions=7)", "tracker", "cpu"), games=1, seed=2, points_to_win=2, max_steps=2000, learn=False
)


def results(db) -> dict[tuple[str, str], tuple]:
    """Each stored match's seed, the last line of its error, and its games without wall times."""
    with ResultStore(db, readonly=True) as store:
        (tournament,) = store.tournaments()
        matches = store.matches(tournament.id)
    return {
        m.key: (
            m.seed,
            m.error and m.error.strip().splitlines()[-1],
            [(g.points, g.steps, g.truncated) for g in m.games],
        )
        for m in matches
    }


@pytest.fixture(scope="module")
def local_results(tmp_path_factory) -> dict[tuple[str, str], tuple]:
    db = tmp_path_factory.mktemp("local") / "local.db"
    run_tournament(db, CONFIG, LocalExecutor(workers=2))
    return results(db)


def test_a_failing_match_is_recorded_and_the_others_are_played(local_results):
    assert set(local_results) == {task.key for task in schedule(CONFIG)}
    for (right, left), (_seed, error, games) in local_results.items():
        if "random(actions=7)" in (right, left):
            assert error is not None and error.startswith("IndexError") and games == []
        else:
            assert error is None and len(games) == 2 and all(max(points.values()) == 2 for points, *_ in games)


@pytest.mark.skipif(importlib.util.find_spec("ray") is None, reason="Ray is not installed")
def test_an_unreachable_or_malformed_ray_address_fails_at_once():
    with socket.socket() as probe:  # a port nobody listens on: bound, never listening
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
        with pytest.raises(BackendError, match=f"cannot reach Ray at 127.0.0.1:{port}"):
            make_executor("ray", 2, f"127.0.0.1:{port}")
    with pytest.raises(BackendError, match="HOST:PORT"):
        make_executor("ray", 2, "head-without-port")


def test_backend_choice_is_checked():
    with pytest.raises(BackendError, match="unknown backend"):
        make_executor("slurm", 2)
    with pytest.raises(BackendError, match="--address is for --backend ray"):
        make_executor("local", 2, "ray://head:10001")


@pytest.mark.skipif(
    importlib.util.find_spec("ray") is None, reason="Ray is not installed: pip install 'mprl-arena[ray]'"
)
def test_ray_backend_stores_what_the_local_pool_stores(tmp_path, local_results):
    import ray

    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        db = tmp_path / "ray.db"
        run_tournament(db, CONFIG, RayExecutor(workers=2))
        assert ray.is_initialized()  # the executor left the Ray it did not start running
    finally:
        ray.shutdown()
    assert results(db) == local_results
