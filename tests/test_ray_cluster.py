"""Ray on real clusters on this machine, each node its own raylet: ``ray.cluster_utils.Cluster`` nodes and
``ray start`` processes. The project's code is shipped to the nodes, tasks land on both nodes of a cluster,
killing a node mid-tournament loses no match (its tasks are retried on the other), a node whose Python
lacks the project plays every match with the shipped code, and ``--backend ray`` without ``--address``
joins the cluster that ``ray start`` runs here.

Each test gives Ray a temporary directory of its own (``RAY_TMPDIR``: its sessions, sockets and the address
file ``ray start`` leaves), so it neither finds nor disturbs another Ray on this machine."""

from __future__ import annotations

import json
import os
import shutil
import signal
import site
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Iterator
from contextlib import contextmanager, suppress
from pathlib import Path

import pytest

ray = pytest.importorskip("ray")
from ray.cluster_utils import Cluster  # noqa: E402

from arena.cli.app import app  # noqa: E402
from tests.helpers import runner  # noqa: E402
from tournaments.competitions import ray_backend  # noqa: E402
from tournaments.competitions.ray_backend import PACKAGES, RayExecutor  # noqa: E402
from tournaments.competitions.roundrobin import run_tournament  # noqa: E402
from tournaments.play.rules import GameRules  # noqa: E402
from tournaments.results.configs import TournamentConfig  # noqa: E402
from tournaments.results.records import MatchRecord  # noqa: E402
from tournaments.results.store import ResultStore  # noqa: E402

# slow: it starts Ray clusters; in one xdist group with the other tests that start Ray (tests/conftest.py)
pytestmark = [pytest.mark.slow, pytest.mark.xdist_group("ray")]

ROOT = Path(__file__).resolve().parents[1]
STORE = f"--object-store-memory={150 * 2**20}"  # a ray start node's object store: the size of a Cluster node's

NOTING = '''
import importlib.util
import json
import os
import sys
import time
from pathlib import Path
from typing import Any, ClassVar

from agents.base import Agent


class NotingPlayer(Agent):
    """Stays; at its first step notes where it runs (the Ray node and cluster, the Python, the code shipped
    with its task and where ``tournaments`` was imported from), then waits ``pause`` seconds (so that a node
    can be killed under it)."""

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
            where = {
                "node": context.get_node_id(),
                "cluster": context.gcs_address,
                "python": sys.executable,
                "shipped": context.runtime_env.get("py_modules") or [],
                "tournaments": importlib.util.find_spec("tournaments").origin,
            }
            (Path(self.note) / f"{os.getpid()}-{time.monotonic_ns()}.json").write_text(json.dumps(where))
            time.sleep(self.pause)
        return 0
'''


@pytest.fixture
def plugins(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A folder holding the ``noting`` player as an installed plugin, on this process's path."""
    folder = tmp_path / "plugins"
    folder.mkdir()
    (folder / "noting.py").write_text(NOTING)
    info = folder / "noting-0.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: noting\nVersion: 0\n")
    (info / "entry_points.txt").write_text("[arena.agents]\nnoting = noting:NotingPlayer\n")
    monkeypatch.syspath_prepend(str(folder))
    return folder


@pytest.fixture
def ray_home(monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """Ray's temporary directory for this test, short enough for the unix sockets Ray makes in it."""
    home = Path(tempfile.mkdtemp(prefix="ray-", dir="/tmp"))
    monkeypatch.setenv("RAY_TMPDIR", str(home))
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    yield home
    shutil.rmtree(home, ignore_errors=True)


@pytest.fixture
def notes(tmp_path: Path) -> Path:
    folder = tmp_path / "notes"
    folder.mkdir()
    return folder


def noted(notes: Path) -> list[dict[str, object]]:
    """What each noting player noted: one entry per match it played."""
    return [json.loads(path.read_text()) for path in notes.iterdir()]


def stored_matches(db: Path) -> list[MatchRecord]:
    with ResultStore(db, readonly=True) as store:
        return store.matches(store.tournament().id)


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


def projectless_python(folder: Path) -> Path:
    """A virtual environment with this Python's packages (Ray, the emulator, numpy, torch...) but not this
    project: its site-packages links every entry of this one's except the project's packages and what installs
    them (an editable install's finder and ``.pth``, the distribution's metadata)."""
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(folder)], check=True)
    python = folder / "bin" / "python"
    query = [python, "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"]
    target = Path(subprocess.run(query, capture_output=True, text=True, check=True).stdout.strip())
    user = [site.getusersitepackages()] if site.ENABLE_USER_SITE else []
    for directory in (Path(folder) for folder in [*site.getsitepackages(), *user]):
        for entry in directory.iterdir() if directory.is_dir() else ():
            if not _installs_the_project(entry) and not (target / entry.name).exists():
                (target / entry.name).symlink_to(entry)
    return python


def _installs_the_project(entry: Path) -> bool:
    name = entry.name.lower()
    if name in PACKAGES or name.startswith(("__editable__", "mprl_arena", "mprl-arena")):
        return True
    return entry.suffix in (".pth", ".egg-link") and str(ROOT) in entry.read_text(errors="replace")


def node_environment(plugins: Path) -> dict[str, str]:
    """The environment of a ``ray start`` node: this one's, with only the plugin folder on ``PYTHONPATH`` (so no
    source tree of the project reaches its Python)."""
    return {**{k: v for k, v in os.environ.items() if k != "PYTHONPATH"}, "PYTHONPATH": str(plugins)}


@contextmanager
def ray_start(python: Path, *options: str, env: dict[str, str], cwd: Path) -> Iterator[subprocess.Popen[bytes]]:
    """A ``ray start --block`` process (in a session of its own, its output in ``cwd``/ray-start.log) for the
    ``with`` block; then it is stopped (SIGTERM: Ray drains its node and stops the node's processes) and whatever
    is left of its session is killed."""
    command = [str(python), "-m", "ray.scripts.scripts", "start", "--block", "--disable-usage-stats", *options]
    with (cwd / "ray-start.log").open("wb") as log:
        process = subprocess.Popen(
            command, env=env, cwd=cwd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
        )
    try:
        yield process
    finally:
        process.terminate()
        with suppress(subprocess.TimeoutExpired):
            process.wait(60)
        with suppress(ProcessLookupError):
            os.killpg(process.pid, signal.SIGKILL)
        process.wait()


def wait_for_cpus(
    address: str, cpus: int, process: subprocess.Popen[bytes], log: Path, timeout_s: float = 60.0
) -> None:
    """Wait until the cluster at ``address`` has ``cpus`` CPUs (its nodes have joined), while ``process`` (a
    ``ray start`` writing ``log``) runs."""
    ray.init(address=address, log_to_driver=False, logging_level="WARNING")
    try:
        deadline = time.monotonic() + timeout_s
        while ray.cluster_resources().get("CPU", 0) < cpus:
            assert process.poll() is None, log.read_text(errors="replace")[-4000:]
            assert time.monotonic() < deadline, ray.nodes()
            time.sleep(0.2)
    finally:
        ray.shutdown()


@pytest.fixture
def cluster(
    tmp_path: Path, plugins: Path, ray_home: Path, monkeypatch: pytest.MonkeyPatch
) -> Iterator[tuple[Cluster, object]]:
    # the nodes' processes get the plugin (not the project: that is shipped with the tasks), and the driver's
    # folder, which Ray puts on its workers' path ahead of the shipped code, holds no project
    monkeypatch.setenv("PYTHONPATH", str(plugins))
    monkeypatch.chdir(tmp_path)
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1, "include_dashboard": False})
    second = cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    yield cluster, second
    if ray.is_initialized():
        ray.shutdown()
    cluster.shutdown()


def test_tasks_land_on_both_nodes_with_the_shipped_code_and_a_killed_node_loses_no_match(
    tmp_path, notes, ray_home, cluster
):
    cluster, second = cluster
    players = ("random", "tracker", f"noting(note={notes},pause=3)")
    config = TournamentConfig(players, games=1, seed=0, rules=GameRules(1, 150, timing="simultaneous"), learn=False)
    db = tmp_path / "t.db"
    outcome: list[object] = []
    runner = threading.Thread(
        target=lambda: outcome.append(run_tournament(db, config, RayExecutor(2, cluster.address)))
    )
    runner.start()
    deadline = time.monotonic() + 180
    while len({where["node"] for where in noted(notes)}) < 2:  # a noting match on each node
        assert time.monotonic() < deadline and runner.is_alive(), noted(notes)
        time.sleep(0.1)
    cluster.remove_node(second)  # mid-match: that match is retried on the head
    runner.join(300)
    assert outcome, "the tournament did not end"
    stored = stored_matches(db)
    assert len(stored) == 6 and all(match.error is None for match in stored), [m.error for m in stored]
    for where in noted(notes):  # every task has the project's packages shipped, and imports them from there
        assert len(where["shipped"]) == len(PACKAGES) and all(m.startswith("gcs://") for m in where["shipped"])
        assert where["tournaments"].startswith(str(ray_home)), where


def test_a_node_without_the_project_plays_every_match_with_the_shipped_code(
    tmp_path, plugins, notes, ray_home, monkeypatch
):
    """The head has no CPU, so every match runs on the other node, a ``ray start`` whose Python has the
    dependencies and not the project. Without the shipped code every match fails there, as an infrastructure
    failure; with it, the rerun plays them all, importing the project from what was shipped."""
    python = projectless_python(tmp_path / "venv")
    env = node_environment(plugins)
    probe = subprocess.run([python, "-c", "import tournaments"], env=env, cwd=tmp_path, capture_output=True)
    assert b"No module named 'tournaments'" in probe.stderr, probe.stderr
    monkeypatch.chdir(tmp_path)  # the driver's folder, which Ray puts on its workers' path, holds no project
    players = ("tracker", f"noting(note={notes})")
    config = TournamentConfig(players, games=1, seed=0, rules=GameRules(1, 150, timing="simultaneous"), learn=False)
    db = tmp_path / "t.db"
    cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 0, "include_dashboard": False})
    head = cluster.head_node.node_id
    try:
        node_options = (f"--address={cluster.address}", "--num-cpus=1", "--dashboard-agent-listen-port=0", STORE)
        with ray_start(python, *node_options, env=env, cwd=tmp_path) as node:
            wait_for_cpus(cluster.address, 1, node, tmp_path / "ray-start.log")
            with monkeypatch.context() as patch:
                patch.setattr(ray_backend, "shipped_code", lambda: {})
                run_tournament(db, config, RayExecutor(1, cluster.address))
            failed = stored_matches(db)
            assert len(failed) == 2 and all(match.infrastructure for match in failed), [m.error for m in failed]
            assert all("No module named 'tournaments'" in (match.error or "") for match in failed), failed[0].error
            run_tournament(db, config, RayExecutor(1, cluster.address))
    finally:
        cluster.shutdown()
    stored = stored_matches(db)
    assert len(stored) == 2 and all(match.error is None for match in stored), [m.error for m in stored]
    (first, second) = noted(notes)  # the noting player's two matches, on the node, with the shipped code
    for where in (first, second):
        assert where["python"] == str(python) and where["node"] != head
        assert len(where["shipped"]) == len(PACKAGES) and where["tournaments"].startswith(str(ray_home)), where


def test_the_ray_backend_without_an_address_joins_the_cluster_ray_start_runs_here(tmp_path, plugins, notes, ray_home):
    """``ray start --head`` (on ports of its own) runs here; ``arena tournament --backend ray`` without ``--address``
    plays its matches on it, as ``ray.init()`` would, rather than failing because it asks that cluster for
    ``--workers`` CPUs, as it does a Ray it starts."""
    port = free_port()
    ports = (f"--port={port}", f"--ray-client-server-port={free_port()}", f"--dashboard-port={free_port()}")
    head_options = ("--head", *ports, "--dashboard-agent-listen-port=0", "--include-dashboard=false", "--num-cpus=1")
    with ray_start(Path(sys.executable), *head_options, STORE, env=node_environment(plugins), cwd=tmp_path) as head:
        wait_for_cpus(f"127.0.0.1:{port}", 1, head, tmp_path / "ray-start.log")
        db = tmp_path / "t.db"
        arguments = ["tournament", "--agents", f"tracker,noting(note={notes})", "--games", "1", "--points", "1"]
        result = runner.invoke(app, [*arguments, "--max-steps", "150", "--backend", "ray", "--db", str(db)])
    assert result.exit_code == 0, result.output
    assert len(stored := stored_matches(db)) == 2 and all(match.error is None for match in stored), stored
    clusters = {where["cluster"].rpartition(":")[2] for where in noted(notes)}
    assert clusters == {str(port)} and all(len(where["shipped"]) == len(PACKAGES) for where in noted(notes))
