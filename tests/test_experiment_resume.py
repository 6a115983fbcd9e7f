"""``arena experiment`` keeps every finished run in ``--out``'s SQLite file: a killed experiment rerun with the
same command plays only the runs it had not finished, and writes the files a whole run would have (real short
games, the real SQLite file)."""

from __future__ import annotations

import csv
import json
import signal
from pathlib import Path

import pytest

from arena.cli.app import app
from arena.core.signals import Interrupted
from tests.helpers import runner
from tournaments.competitions import experiments
from tournaments.competitions.executors import LocalExecutor, run_job
from tournaments.play.rules import ConfigError, GameRules
from tournaments.reports.experiments import load_results
from tournaments.results.configs import ExperimentConfig
from tournaments.results.store import ResultStore

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses

QUICK = ["--episodes", "2", "--points", "1", "--max-steps", "400", "--workers", "1"]


def fig3(out: Path, *extra: str) -> list[str]:
    return ["experiment", "fig3", "--only", "ql,mprl", *QUICK, *extra, "--out", str(out)]


def rows_without_wall_times(path: Path) -> list[dict[str, str]]:
    with open(path) as file:
        return [{key: value for key, value in row.items() if key != "wall_s"} for row in csv.DictReader(file)]


def test_a_killed_experiment_resumes_with_the_runs_it_had_not_finished(tmp_path, monkeypatch):
    whole = runner.invoke(app, fig3(tmp_path / "whole", "--seeds", "2"))
    assert whole.exit_code == 0, whole.output

    real_train = experiments.train
    played: list[tuple[str, int]] = []

    def killed_at_mprl(config, *args, **kwargs):
        if config.learner == "mprl":
            raise Interrupted(signal.SIGINT)  # Ctrl-C (the runs played in this process, one by one, ql's first)
        played.append((config.learner, config.seed))
        return real_train(config, *args, **kwargs)

    monkeypatch.setattr(experiments, "train", killed_at_mprl)
    monkeypatch.setattr(LocalExecutor, "run", lambda _self, jobs: map(run_job, jobs))
    out = tmp_path / "killed"
    killed = runner.invoke(app, fig3(out, "--seeds", "2"))
    assert killed.exit_code == 130 and "interrupted: 2 of 4 runs stored" in killed.output
    assert played == [("ql", 0), ("ql", 1)] and not (out / "fig3.csv").exists()
    with ResultStore(out / "experiment.sqlite", readonly=True) as store:
        finished = [run for run in store.trainings() if store.curve(run)]
        assert sorted((run.config.learner, run.config.seed) for run in finished) == [("ql", 0), ("ql", 1)]

    def note(config, *args, **kwargs):
        played.append((config.learner, config.seed))
        return real_train(config, *args, **kwargs)

    monkeypatch.setattr(experiments, "train", note)
    played.clear()
    resumed = runner.invoke(app, fig3(out, "--seeds", "2"))
    assert resumed.exit_code == 0, resumed.output
    assert played == [("mprl", 0), ("mprl", 1)]  # ql's runs were read back, not played again
    assert "2 of 4 runs were read back" in resumed.output
    assert rows_without_wall_times(out / "fig3.csv") == rows_without_wall_times(tmp_path / "whole" / "fig3.csv")

    played.clear()
    more = runner.invoke(app, fig3(out, "--seeds", "3"))  # another seed: only its runs are played
    assert more.exit_code == 0, more.output
    assert played == [("ql", 2), ("mprl", 2)] and "4 of 6 runs were read back" in more.output
    assert len(rows_without_wall_times(out / "fig3.csv")) == 2 * 3 * 2


def test_an_out_folder_of_another_experiment_or_of_anything_else_is_refused(tmp_path):
    out = tmp_path / "exp"
    assert runner.invoke(app, fig3(out, "--seeds", "1")).exit_code == 0
    before = (out / "fig3.csv").read_bytes()
    other = runner.invoke(app, ["experiment", "fig3", "--only", "ql", *QUICK[2:], "--episodes", "3", "--out", str(out)])
    assert other.exit_code == 2 and "holds another experiment" in other.output and "episodes=2" in other.output
    assert (out / "fig3.csv").read_bytes() == before  # nothing overwritten
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "mine.txt").write_text("keep me")
    refused = runner.invoke(app, fig3(tmp_path / "notes", "--seeds", "1"))
    assert refused.exit_code == 2 and "holds no experiment to resume" in refused.output
    assert sorted(path.name for path in (tmp_path / "notes").iterdir()) == ["mine.txt"]


def test_an_experiment_csv_reads_back_as_its_runs(tmp_path):
    out = tmp_path / "exp"
    assert runner.invoke(app, fig3(out, "--seeds", "2")).exit_code == 0
    runs = load_results(out / "fig3.csv")  # what benchmarks/experiment_summary.py pairs across CSVs
    assert sorted((run.variant.spec, run.seed) for run in runs) == [("mprl", 0), ("mprl", 1), ("ql", 0), ("ql", 1)]
    assert all(len(run.rewards) == 2 and set(run.rewards) <= {-1, 0, 1} for run in runs)  # games to 1 point


def test_an_experiment_config_is_checked_and_its_folder_holds_it(tmp_path):
    with pytest.raises(ConfigError, match="episodes must be at most 1000000"):
        ExperimentConfig("fig3", episodes=10**7, rules=GameRules(1, 400), opponent="cpu")
    with pytest.raises(ConfigError, match="sticky"):
        ExperimentConfig("fig3", episodes=1, rules=GameRules(1, 400, sticky=2.0), opponent="cpu")
    out = tmp_path / "exp"
    assert runner.invoke(app, [*fig3(out, "--seeds", "1"), "--openings", "noop:5", "--sticky", "0.25"]).exit_code == 0
    stored = ExperimentConfig.from_dict(json.loads((out / "experiment.json").read_text())["config"])
    assert stored == ExperimentConfig("fig3", 2, GameRules(1, 400, "noop:5", 0.25), "cpu")
    assert json.loads((out / ".arena-run").read_text()) == {"kind": "experiment", "config": stored.digest()}
