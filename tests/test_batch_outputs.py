"""A batch's outputs are known before any job runs: every job's files are what it writes, and jobs whose files
collide (a tournament ``t`` writes ``plots/t-ratings.png``, a league named ``t-ratings.png`` makes a folder
there) are refused in one line before anything is played or made."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

import pytest

from tests.helpers import arena, refused
from tournaments.batch.config import BatchConfigError, parse_config

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses

COLLIDING = """\
[[jobs]]
kind = "tournament"
name = "t"
players = ["tracker", "random"]
points = 1

[[jobs]]
kind = "pendulum"
name = "t-ratings.png"
players = ["mpc"]
episodes = 1
seeds = 1
max_steps = 20
"""
EVERY_KIND = """\
[[jobs]]
kind = "tournament"
name = "t"
players = ["tracker", "random"]
points = 1

[[jobs]]
kind = "play"
name = "p"
players = ["tracker", "random"]
games = 2
points = 1

[[jobs]]
kind = "pendulum"
name = "league"
players = ["mpc"]
episodes = 1
seeds = 1
max_steps = 20
"""
SAID = "jobs t and t-ratings.png both write plots/t-ratings.png in the output folder; rename one of them"


def test_jobs_whose_outputs_collide_are_refused_when_the_config_is_read() -> None:
    with pytest.raises(BatchConfigError, match=re.escape(SAID)):
        parse_config(tomllib.loads(COLLIDING))
    swapped = COLLIDING.split("\n\n")
    with pytest.raises(BatchConfigError, match=re.escape("jobs t-ratings.png and t both write plots/t-ratings.png")):
        parse_config(tomllib.loads(f"{swapped[1]}\n\n{swapped[0]}"))


def test_a_colliding_batch_plays_nothing_and_makes_no_folder(tmp_path: Path) -> None:
    config, out = tmp_path / "b.toml", tmp_path / "out"
    config.write_text(COLLIDING)
    for _ in range(2):  # a rerun says the same
        refused(arena("batch", config, "--out", out), SAID)
    assert not out.exists()


def test_every_file_a_batch_writes_is_an_output_of_its_jobs_or_of_the_batch(tmp_path: Path) -> None:
    config, out = tmp_path / "b.toml", tmp_path / "out"
    config.write_text(EVERY_KIND)
    assert arena("batch", config, "--out", out).exit_code == 0
    written = {path.relative_to(out).as_posix() for path in out.rglob("*") if path.is_file()}
    batch = {".arena-run", "batch.toml", "report.html", "results.sqlite", "results.sqlite.lock"}
    jobs = {output for job in parse_config(tomllib.loads(EVERY_KIND)).jobs for output in job.outputs}
    assert written - {"results.sqlite-wal", "results.sqlite-shm"} == batch | jobs
