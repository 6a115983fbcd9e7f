"""Real processes racing on one results file: openers of a new file never lose it, starters of one config get
one run, and a second live writer of a run is refused up front, naming the first, while readers go on."""

from __future__ import annotations

import multiprocessing
from dataclasses import replace
from pathlib import Path

import pytest

from tournaments.play.rules import GameRules
from tournaments.results.configs import TournamentConfig, TrainingConfig
from tournaments.results.leases import RunBusyError
from tournaments.results.store import ResultStore

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses

CONFIG = TournamentConfig(
    ("random", "tracker"), games=1, seed=0, rules=GameRules(1, 200, timing="simultaneous"), learn=False
)
TRAINING = TrainingConfig(
    learner="ql", opponent="cpu", episodes=1, steps=None, seed=0, rules=GameRules(1, 200, timing="simultaneous"),
    eval_every=0, eval_games=0,
)  # fmt: skip
TRIALS = 20
CONTEXT = multiprocessing.get_context("fork")  # the processes start at once: a race, not a queue


def _start(db: Path, seed: int, barrier, results, training: bool) -> None:
    barrier.wait()
    try:
        with ResultStore(db) as store:
            run = store.start(replace(TRAINING if training else CONFIG, seed=seed))
            results.put(("ok", run.id))
    except RunBusyError as error:
        results.put(("busy", str(error)))
    except Exception as error:
        results.put(("error", f"{type(error).__name__}: {error}"))


def race(db: Path, seeds: list[int], training: bool = False) -> list[tuple[str, object]]:
    """Start one process per seed on ``db`` at the same moment; what each said."""
    barrier, results = CONTEXT.Barrier(len(seeds)), CONTEXT.Queue()
    processes = [CONTEXT.Process(target=_start, args=(db, seed, barrier, results, training)) for seed in seeds]
    for process in processes:
        process.start()
    said = [results.get(timeout=60) for _ in processes]
    for process in processes:
        process.join(60)
    return said


def test_racing_openers_of_a_new_file_never_lose_it(tmp_path: Path) -> None:
    for trial in range(TRIALS):
        db = tmp_path / f"{trial}.db"
        said = race(db, [1, 2, 3])
        assert all(status == "ok" for status, _ in said), said
        with ResultStore(db, readonly=True) as store:
            assert sorted(t.config.seed for t in store.tournaments()) == [1, 2, 3], trial
        assert not [path for path in tmp_path.iterdir() if ".partial" in path.name]


@pytest.mark.parametrize("training", [False, True], ids=["tournament", "training"])
def test_racing_starters_of_one_config_get_one_run(tmp_path: Path, training: bool) -> None:
    for trial in range(TRIALS):
        db = tmp_path / f"{trial}.db"
        said = race(db, [7, 7, 7, 7], training)
        assert not [text for status, text in said if status == "error"], said
        ids = {run_id for status, run_id in said if status == "ok"}
        assert len(ids) == 1, said
        with ResultStore(db, readonly=True) as store:
            assert len(store.trainings() if training else store.tournaments()) == 1, trial


def _hold(db: Path, ready, done) -> None:
    with ResultStore(db) as store:
        store.start(CONFIG)
        ready.set()
        done.wait(60)


def test_a_second_live_writer_is_refused_naming_the_first_and_readers_go_on(tmp_path: Path) -> None:
    db = tmp_path / "r.db"
    ready, done = CONTEXT.Event(), CONTEXT.Event()
    holder = CONTEXT.Process(target=_hold, args=(db, ready, done))
    holder.start()
    try:
        assert ready.wait(60)
        with ResultStore(db) as store, pytest.raises(RunBusyError, match=f"being written by process {holder.pid}"):
            store.start(CONFIG)
        with ResultStore(db) as store:  # another run of the same file is free
            store.start(replace(CONFIG, seed=1))
        with ResultStore(db, readonly=True) as reader:
            assert [t.config.seed for t in reader.tournaments()] == [0, 1]
    finally:
        done.set()
        holder.join(60)
    with ResultStore(db) as store:  # its writer gone, however it ended, the run resumes
        assert store.start(CONFIG).id == 1
