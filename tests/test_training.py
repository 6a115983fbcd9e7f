"""``arena train`` and ``arena experiment`` on real (short) games, and the 95 % band of the figures."""

from __future__ import annotations

import csv

import numpy as np
import pytest

from agents import registry
from arena.cli.app import app
from tests.helpers import runner
from tournaments.competitions import experiments
from tournaments.competitions.executors import LocalExecutor, run_job
from tournaments.competitions.experiments import EXPERIMENTS
from tournaments.results.statistics import mean_band

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses


def test_train_writes_curve_png_and_a_loadable_checkpoint(tmp_path):
    out = tmp_path / "run"
    result = runner.invoke(app, ["train", "mprl", "--vs", "cpu", "--episodes", "2", "--points", "2", "--out", str(out)])
    assert result.exit_code == 0, result.output
    with open(out / "curve.csv") as file:
        rows = list(csv.DictReader(file))
    assert [row["episode"] for row in rows] == ["1", "2"]
    assert all(int(row["game_reward"]) == int(row["points"]) - int(row["opponent_points"]) for row in rows)
    assert (out / "curve.png").stat().st_size > 0
    assert len(registry.create(f"mprl@{out / 'agent.ckpt'}").q) == int(float(rows[-1]["q_states"]))


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["train", "tracker"], "does not learn"),
        (["train", "cpu"], "does not learn"),
        (["train", "mprl", "--episodes", "0"], "--episodes must be at least 1"),
        (["train", "nosuch"], "unknown pong agent"),
        (["experiment", "fig9"], "unknown experiment"),
        (["experiment", "fig3", "--seeds", "0"], "--seeds must be at least 1"),
    ],
)
def test_bad_input_is_one_line_and_exit_code_2(tmp_path, args, message):
    result = runner.invoke(app, [*args, "--out", str(tmp_path / "new")])
    assert result.exit_code == 2
    assert message in result.output


def test_train_refuses_an_output_directory_that_holds_something_else(tmp_path):
    (tmp_path / "notes.txt").write_text("not a training run")
    result = runner.invoke(app, ["train", "mprl", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "holds no training run" in result.output
    assert (tmp_path / "notes.txt").read_text() == "not a training run"


def test_experiments_list_the_papers_variants():
    assert [v.spec for v in EXPERIMENTS["fig3"]()] == ["mpc", "ql", "mprl"]
    fig4 = [v.spec for v in EXPERIMENTS["fig4"]()]
    assert len(fig4) == 13 and len(set(fig4)) == 12  # H_y=5 and r̄=0.1 are the same default point
    assert "mprl(h_y=4,r_agree=0.1,r_disagree=0.0)" in fig4 and "mprl(h_y=5,r_agree=0.1,r_disagree=-0.9)" in fig4
    for spec in fig4:
        registry.create(spec)


def test_fig4_variants_with_the_same_spec_share_one_run(tmp_path):
    default = "mprl(h_y=5,r_agree=0.1,r_disagree=0.0)"  # fig4's H_y=5 and r̄=0.1 curves
    args = ["experiment", "fig4", "--only", default, "--episodes", "1", "--seeds", "1", "--points", "1"]
    result = runner.invoke(app, [*args, "--max-steps", "400", "--workers", "1", "--out", str(tmp_path / "fig4")])
    assert result.exit_code == 0, result.output
    assert "1 runs of 1 episodes" in result.output
    with open(tmp_path / "fig4" / "fig4.csv") as file:
        rows = list(csv.DictReader(file))
    assert [row["label"] for row in rows] == ["H_y=5", "r̄=0.1"]
    assert rows[0]["game_reward"] == rows[1]["game_reward"] and rows[0]["steps"] == rows[1]["steps"]


def test_a_failed_run_is_reported_the_finished_ones_are_written_and_the_exit_code_is_1(tmp_path, monkeypatch):
    real_train = experiments.train

    def train(config, *args, **kwargs):
        if config.learner == "ql":
            raise RuntimeError("the emulator broke")
        return real_train(config, *args, **kwargs)

    monkeypatch.setattr(experiments, "train", train)
    monkeypatch.setattr(LocalExecutor, "run", lambda _self, jobs: map(run_job, jobs))  # in this process: the patch runs
    args = ["experiment", "fig3", "--only", "ql,mprl", "--episodes", "1", "--seeds", "1", "--points", "1"]
    result = runner.invoke(app, [*args, "--max-steps", "400", "--workers", "1", "--out", str(tmp_path / "fig3")])
    assert result.exit_code == 1
    assert "ql seed 0 failed" in result.output and "RuntimeError: the emulator broke" in result.output
    assert "1 run(s) failed" in result.output
    with open(tmp_path / "fig3" / "fig3.csv") as file:
        assert [row["label"] for row in csv.DictReader(file)] == ["MPRL"]
    assert (tmp_path / "fig3" / "fig3.png").read_bytes().startswith(b"\x89PNG")


def test_mean_band_is_the_student_t_interval():
    runs = np.array([[0.0, 10.0], [2.0, 10.0], [4.0, 10.0]])
    mean, low, high = mean_band(runs)
    assert mean.tolist() == [2.0, 10.0]
    assert high[0] - mean[0] == pytest.approx(4.302653 * 2.0 / np.sqrt(3))
    assert low[1] == high[1] == 10.0
