"""The execution backends on real matches and learning runs: a failing job is recorded and the rest go
on; Ray gives the same store as the local process pool, and two workers the same experiment as one."""

from __future__ import annotations

import importlib.util
import math
import os
import socket
import sys

import pytest

from tournaments.competitions.executors import BackendError, LocalExecutor, make_executor
from tournaments.competitions.experiments import TrainingJob, run_experiment
from tournaments.competitions.ray_backend import RAY_TRIES, RayExecutor
from tournaments.competitions.roundrobin import run_tournament
from tournaments.competitions.schedule import schedule
from tournaments.play.rules import GameRules
from tournaments.results.configs import ExperimentConfig, TournamentConfig
from tournaments.results.store import ResultStore

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses

# random(actions=7) is refused when its match builds it (a config made here skips the checks `arena tournament`
# makes before anything runs), so each of its matches fails inside a worker.
CONFIG = TournamentConfig(
    ("random(actions=7)", "tracker", "cpu"),
    games=1,
    seed=2,
    rules=GameRules(2, 2000, timing="simultaneous"),
    learn=False,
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
            assert error is not None and error.startswith("agents.parameters.ParameterError: random parameter actions")
            assert games == []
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
@pytest.mark.xdist_group("ray")  # tests that start Ray run one after another (tests/conftest.py)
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


UNIMPORTABLE = """
from pathlib import Path


def rebuilt(count: str, fails: int, value: int) -> "Echo":
    tries = Path(count)
    tried = int(tries.read_text()) + 1 if tries.exists() else 1
    tries.write_text(str(tried))
    if tried <= fails:  # as on a node without the project's dependencies
        raise ModuleNotFoundError("No module named 'numpy'")
    return Echo(count, fails, value)


class Echo:
    name = "echo"
    limit_s = None

    def __init__(self, count: str, fails: int, value: int) -> None:
        self.count, self.fails, self.value = count, fails, value

    def __reduce__(self):
        return rebuilt, (self.count, self.fails, self.value)

    def run(self):
        return ("ran", self.value)

    def failed(self, error, wall_s, infrastructure=False):
        return ("failed", error, infrastructure)
"""


@pytest.mark.skipif(
    importlib.util.find_spec("ray") is None, reason="Ray is not installed: pip install 'mprl-arena[ray]'"
)
@pytest.mark.xdist_group("ray")  # tests that start Ray run one after another (tests/conftest.py)
def test_ray_backend_tries_a_job_its_node_cannot_import_again_and_names_the_real_tries(tmp_path, monkeypatch):
    """A job whose node cannot import it (it raises ModuleNotFoundError as it is unpickled there) is tried
    again; one that never imports is an infrastructure failure after the tries the message names."""
    import ray

    (tmp_path / "unimportable.py").write_text(UNIMPORTABLE)
    monkeypatch.syspath_prepend(str(tmp_path))
    from unimportable import Echo  # type: ignore[import-not-found]

    path = os.pathsep.join([str(tmp_path), *sys.path])
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False, runtime_env={"env_vars": {"PYTHONPATH": path}})
    try:
        jobs = [Echo(str(tmp_path / "twice"), 2, 7), Echo(str(tmp_path / "always"), 99, 8)]
        results = sorted(RayExecutor(workers=1).run(jobs), key=str)
    finally:
        ray.shutdown()
    assert results[1] == ("ran", 7)
    failed, error, infrastructure = results[0]
    assert failed == "failed" and infrastructure, results
    assert f"during echo after {RAY_TRIES} tries: " in error and "No module named 'numpy'" in error, error
    assert (tmp_path / "always").read_text() == str(RAY_TRIES)


QUICK_FIG3 = ExperimentConfig("fig3", episodes=1, rules=GameRules(1, 400), opponent="cpu")


def test_an_experiment_on_two_workers_gives_the_rows_of_one() -> None:
    def rows(workers: int) -> list[list[dict[str, object]]]:
        """Every run's rows without wall times, NaN (a share a player does not have) as None."""
        experiment = run_experiment(QUICK_FIG3, 2, LocalExecutor(workers), only=("ql", "mprl"))
        assert experiment.failed == []
        return [
            [
                {k: None if isinstance(v, float) and math.isnan(v) else v for k, v in row.items() if k != "wall_s"}
                for row in run.rows
            ]
            for run in experiment.runs
        ]

    one = rows(1)
    assert [(run[0]["spec"], run[0]["seed"]) for run in one] == [("ql", 0), ("ql", 1), ("mprl", 0), ("mprl", 1)]
    assert rows(2) == one


def test_a_failing_learning_run_is_returned_with_its_traceback_and_the_others_finish() -> None:
    jobs = [TrainingJob(QUICK_FIG3.training(spec, 0)) for spec in ("nosuch", "ql")]  # no player is called nosuch
    runs = {run.spec: run for run in LocalExecutor(workers=2).run(jobs)}
    assert runs["nosuch"].rows == [] and (runs["nosuch"].error or "").startswith("Traceback")
    assert "nosuch" in (runs["nosuch"].error or "").strip().splitlines()[-1]
    assert runs["ql"].error is None and [row["episode"] for row in runs["ql"].rows] == [1]
