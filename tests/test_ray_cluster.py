"""Ray on a real multi-node cluster on this machine (``ray.cluster_utils.Cluster``: a head and a second node,
each its own raylet): the project's code is shipped to the nodes, tasks land on both, and killing a node
mid-tournament loses no match (its tasks are retried on the other)."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")
from ray.cluster_utils import Cluster  # noqa: E402

from tournaments.competitions.executors import RayExecutor  # noqa: E402
from tournaments.competitions.roundrobin import run_tournament  # noqa: E402
from tournaments.results.configs import TournamentConfig  # noqa: E402
from tournaments.results.store import ResultStore  # noqa: E402

NOTING = '''
import os
import time
from pathlib import Path
from typing import Any, ClassVar

from agents.base import Agent


class NotingPlayer(Agent):
    """Stays; at its first step notes the Ray node it runs on and the code shipped with its task, then
    waits ``pause`` seconds (so that a node can be killed under it)."""

    name: ClassVar[str] = "noting"
    reads_pixels = False

    def __init__(self, note: str = "", pause: float = 0.0) -> None:
        super().__init__()
        self.note, self.pause, self.noted = note, pause, False

    def act(self, observation: Any) -> int:
        if not self.noted:
            import ray

            self.noted = True
            context = ray.get_runtime_context()
            shipped = context.runtime_env.get("py_modules") or []
            (Path(self.note) / f"{context.get_node_id()}-{os.getpid()}").write_text(" ".join(shipped))
            time.sleep(self.pause)
        return 0
'''


@pytest.fixture
def cluster(tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    plugins = tmp_path / "plugins"
    plugins.mkdir()
    (plugins / "noting.py").write_text(NOTING)
    info = plugins / "noting-0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: noting\nVersion: 0\n")
    (info / "entry_points.txt").write_text("[arena.agents]\nnoting = noting:NotingPlayer\n")
    # the nodes' processes get the plugin (not the project: that is shipped with the tasks)
    monkeypatch.setenv("PYTHONPATH", str(plugins))
    monkeypatch.syspath_prepend(str(plugins))
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
    second = cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    yield cluster, second
    if ray.is_initialized():
        ray.shutdown()
    cluster.shutdown()


def test_tasks_land_on_both_nodes_with_the_shipped_code_and_a_killed_node_loses_no_match(tmp_path, cluster):
    cluster, second = cluster
    note = tmp_path / "notes"
    note.mkdir()
    players = ("random", "tracker", f"noting(note={note},pause=3)")
    config = TournamentConfig(players, games=1, seed=0, points_to_win=1, max_steps=150, learn=False)
    db = tmp_path / "t.db"
    outcome: list[object] = []
    runner = threading.Thread(
        target=lambda: outcome.append(run_tournament(db, config, RayExecutor(2, cluster.address)))
    )
    runner.start()
    deadline = time.monotonic() + 180
    while len({path.name.split("-")[0] for path in note.iterdir()}) < 2:  # a noting match on each node
        assert time.monotonic() < deadline and runner.is_alive(), list(note.iterdir())
        time.sleep(0.1)
    cluster.remove_node(second)  # mid-match: that match is retried on the head
    runner.join(300)
    assert outcome, "the tournament did not end"
    with ResultStore(db, readonly=True) as store:
        stored = store.matches(store.tournament().id)
    assert len(stored) == 6 and all(match.error is None for match in stored), [m.error for m in stored]
    shipped = [path.read_text().split() for path in note.iterdir()]  # the project's three packages, every task
    assert all(len(modules) == 3 and all(m.startswith("gcs://") for m in modules) for modules in shipped), shipped
