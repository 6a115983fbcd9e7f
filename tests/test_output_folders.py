"""One claim on an output folder for `train`, `experiment` and `batch` (arena.core.folders): each writes only
into a folder that is new, empty or its own run's, so none overwrites another's results; and two commands
started at once on one run get one writer (the store's lease), the other refused before it plays. A batch
killed mid-run leaves only whole files, and its rerun clears what the kill left."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from arena.core.files import PARTIAL
from tests.helpers import ARENA, KILL_TIMEOUT_S, ROOT, TWO_JOBS_BATCH, arena, count_rows, partials, refused

BATCH = """\
workers = 1

[[jobs]]
kind = "play"
name = "agent"
players = ["tracker", "random"]
points = 1
max_steps = 300
"""
TRAIN = ["train", "ql", "--episodes", "1", "--points", "1", "--max-steps", "300"]


def test_train_and_experiment_refuse_a_batch_folder_and_the_batch_result_stays(tmp_path: Path) -> None:
    config, out = tmp_path / "batch.toml", tmp_path / "bo"
    config.write_text(BATCH)
    assert arena("batch", config, "--out", out).exit_code == 0
    before = (out / "agent.json").read_bytes()
    refused(arena(*TRAIN, "--out", out), f"{out} holds a batch, not a training run")
    refused(arena("experiment", "fig3", "--episodes", "1", "--seeds", "1", "--out", out), "holds a batch")
    assert (out / "agent.json").read_bytes() == before
    again = arena("batch", config, "--out", out)
    assert again.exit_code == 0 and "already played" in again.stdout


def test_a_batch_refuses_a_training_folder_and_a_training_run_resumes_its_own(tmp_path: Path) -> None:
    config, out = tmp_path / "batch.toml", tmp_path / "run"
    config.write_text(BATCH)
    assert arena(*TRAIN, "--out", out).exit_code == 0
    refused(arena("batch", config, "--out", out), "holds a training run, not a batch")
    assert arena(*TRAIN, "--out", out).exit_code == 0  # its own run: read back
    refused(arena(*TRAIN[:-1], "400", "--out", out), "holds another training run (max_steps 400 here, 300 there)")


def test_a_second_training_on_a_folder_being_written_is_refused_and_the_folder_holds_one_run(tmp_path: Path) -> None:
    """The same command started again while the first one writes its folder: the second is refused in one line
    naming the first one's process, on a machine of any speed (it starts once the first has stored its run)."""
    out = tmp_path / "run"
    command = [*ARENA, *TRAIN[:-1], "3000", "--episodes", "10000", "--out", str(out)]
    first = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + KILL_TIMEOUT_S
        while count_rows(out / "results.sqlite", "curve_point") == 0 and first.poll() is None:
            assert time.monotonic() < deadline, "the first training stored no game"
            time.sleep(0.02)
        second = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)
    finally:
        first.send_signal(signal.SIGINT)
        _, first_err = first.communicate(timeout=300)
    assert second.returncode == 2, second.stderr
    assert f"is being written by process {first.pid}" in second.stderr and "Traceback" not in second.stderr
    assert first.returncode == 130, first_err
    assert count_rows(out / "results.sqlite", "training") == 1


def test_a_claim_placed_by_another_run_between_its_reads_is_read_again(tmp_path: Path, monkeypatch) -> None:
    """The race of two runs started at once on one folder, made certain: the other run's marker appears after
    this one found none and before it lists the folder; the claim reads the marker again instead of taking it
    for a folder that holds something else."""
    from arena.core import folders

    out = tmp_path / "run"
    out.mkdir()
    read = folders._marker

    def the_other_run_claims_it_meanwhile(folder: Path):
        claim = read(folder)
        if claim is None:
            assert folders._place_marker(folder, "train", "d1")
        return claim

    monkeypatch.setattr(folders, "_marker", the_other_run_claims_it_meanwhile)
    assert folders.claim_folder(out, "train", "d1") is True  # the same run: this one resumes it
    (out / folders.MARKER).unlink()
    with pytest.raises(folders.FolderError, match="holds another train"):  # another run: refused as such
        folders.claim_folder(out, "train", "d2")


# -- a batch folder claimed by its marker --------------------------------------------------------------------


@pytest.fixture(scope="module")
def batch_config(tmp_path_factory: pytest.TempPathFactory) -> Path:
    config = tmp_path_factory.mktemp("batch") / "batch.toml"
    config.write_text(TWO_JOBS_BATCH)
    return config


@pytest.mark.slow
def test_a_batch_refuses_a_folder_it_did_not_make_unless_it_is_empty(tmp_path: Path, batch_config: Path) -> None:
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "report.html").write_text("my own report")
    (mine / "pair.json").write_text("my own data")
    refused(arena("batch", batch_config, "--out", mine), str(mine), "not empty")
    assert sorted(p.name for p in mine.iterdir()) == ["pair.json", "report.html"]
    assert (mine / "report.html").read_text() == "my own report"
    empty = tmp_path / "empty"
    empty.mkdir()
    result = arena("batch", batch_config, "--out", empty)
    assert result.exit_code == 0, result.output
    assert (empty / ".arena-run").is_file() and (empty / "report.html").is_file()
    again = arena("batch", batch_config, "--out", empty)  # the marker claims it: a rerun resumes
    assert again.exit_code == 0 and "already" in again.stdout
    (empty / ".arena-run").unlink()  # results that no marker claims are no batch's to resume
    refused(arena("batch", batch_config, "--out", empty), str(empty), "not empty")


@pytest.mark.slow
def test_a_killed_batch_leaves_only_whole_files_and_its_rerun_clears_what_it_left(
    tmp_path: Path, batch_config: Path
) -> None:
    out = tmp_path / "out"
    command = [*ARENA, "batch", str(batch_config), "--out", str(out)]
    for delay in (4.0, 7.0):
        process = subprocess.Popen(
            command, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
        )
        time.sleep(delay)
        os.killpg(process.pid, signal.SIGKILL)  # the batch and its workers, as a killed container would be
        process.wait()
        for path in out.rglob("*"):
            if path.is_file() and PARTIAL not in path.name and not path.name.startswith("results.sqlite"):
                assert path.stat().st_size > 0, path
                if path.suffix == ".png":
                    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", path
                if path.suffix == ".json":
                    json.loads(path.read_text())
    (out / "plots" / f".pair-ratings.png.x{PARTIAL}.png").write_bytes(b"")  # as a kill mid-write leaves one
    finished = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=600, check=False)
    assert finished.returncode == 0, finished.stderr
    assert partials(out) == []
    for png in (out / "plots").glob("*.png"):
        assert png.stat().st_size > 0 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
