"""One claim on an output folder for `train`, `experiment` and `batch` (arena.core.folders): each writes only
into a folder that is new, empty or its own run's, so none overwrites another's results; and two commands
started at once on one run get one writer (the store's lease), the other refused before it plays."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from arena.cli.app import app

ROOT = Path(__file__).resolve().parents[1]
runner = CliRunner()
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


def arena(*args: object):
    return runner.invoke(app, [str(arg) for arg in args])


def one_line(result, *words: str) -> None:
    assert result.exit_code == 2, result.output
    assert result.stderr.count("\n") == 1 and result.stderr.startswith("error: "), result.stderr
    for word in words:
        assert word in result.stderr, result.stderr


def test_train_and_experiment_refuse_a_batch_folder_and_the_batch_result_stays(tmp_path: Path) -> None:
    config, out = tmp_path / "batch.toml", tmp_path / "bo"
    config.write_text(BATCH)
    assert arena("batch", config, "--out", out).exit_code == 0
    before = (out / "agent.json").read_bytes()
    one_line(arena(*TRAIN, "--out", out), f"{out} holds a batch, not a training run")
    one_line(arena("experiment", "fig3", "--episodes", "1", "--seeds", "1", "--out", out), "holds a batch")
    assert (out / "agent.json").read_bytes() == before
    again = arena("batch", config, "--out", out)
    assert again.exit_code == 0 and "already played" in again.stdout


def test_a_batch_refuses_a_training_folder_and_a_training_run_resumes_its_own(tmp_path: Path) -> None:
    config, out = tmp_path / "batch.toml", tmp_path / "run"
    config.write_text(BATCH)
    assert arena(*TRAIN, "--out", out).exit_code == 0
    one_line(arena("batch", config, "--out", out), "holds a training run, not a batch")
    assert arena(*TRAIN, "--out", out).exit_code == 0  # its own run: read back
    one_line(arena(*TRAIN[:-1], "400", "--out", out), "holds another training run (max_steps 400 here, 300 there)")


def test_two_trainings_started_at_once_on_one_folder_make_one_run(tmp_path: Path) -> None:
    out = tmp_path / "run"
    command = [sys.executable, "-m", "arena.cli.app", *TRAIN[:-1], "3000", "--episodes", "3", "--out", str(out)]
    processes = [
        subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)
    ]
    said = [process.communicate(timeout=300) for process in processes]
    codes = sorted(process.returncode for process in processes)
    assert codes == [0, 2], said
    refused = next(err for process, (_, err) in zip(processes, said, strict=True) if process.returncode == 2)
    assert "is being written by process" in refused and "Traceback" not in refused, refused
    from tournaments.results.store import ResultStore

    with ResultStore(out / "results.sqlite", readonly=True) as store:
        assert len(store.trainings()) == 1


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
