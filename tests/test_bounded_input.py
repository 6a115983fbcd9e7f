"""Bounded, checked input at the CLI (the real commands, the real files): counts with an upper bound, a
path too long for the filesystem, config files that are not UTF-8, nested too deep or endless, more workers
than cores, and resume keys that mean the run (−0.0 is 0.0)."""

from __future__ import annotations

import io
import json
import os
import sqlite3
import subprocess
import zipfile
from pathlib import Path

import numpy
import pytest

from tests.helpers import ARENA, ROOT, arena, arena_environment, copy_of, refused

LEAGUE = ["pendulum", "--agents", "mpc", "--episodes", 1, "--seeds", 1, "--max-steps", 20]
PAIR = ["--agents", "random,tracker", "--games", "1", "--points", "1", "--max-steps", "200", "--workers", "1"]


def test_counts_have_an_upper_bound_stated_in_help(tmp_path: Path) -> None:
    refused(arena("tournament", *PAIR, "--games", 10**12, "--db", tmp_path / "t.db"), "--games must be at most 100000")
    refused(arena("play", "random", "vs", "tracker", "--points", 10**5), "--points must be at most 99")
    refused(arena("experiment", "fig3", "--seeds", 10**6, "--out", tmp_path / "e"), "--seeds must be at most 10000")
    refused(
        arena("tournament", *PAIR, "--act-timeout", 1e9, "--db", tmp_path / "t.db"), "up to 604800, got 1000000000.0"
    )
    assert not (tmp_path / "t.db").exists() and not (tmp_path / "e").exists()
    assert "1-100000" in arena("tournament", "--help").output
    train = ["train", "ql", "--points", 1, "--out", tmp_path / "run"]
    refused(arena(*train, "--steps", 10**11), "--steps must be at most 10000000000")
    refused(arena(*train, "--episodes", 10**7), "--episodes must be at most 1000000")
    assert not (tmp_path / "run").exists()
    shown = " ".join(arena("train", "--help", env={"COLUMNS": "300"}).output.split())
    for bound in ("1-10000000000.", "1-1000000.", "1-99.", "at most 10000000.", "0-10000; ≥ 1 with evaluations."):
        assert bound in shown, bound


@pytest.mark.parametrize(
    ("key", "value", "said"),
    [
        ("games", 10**12, "jobs[0].games: must be ≤ 100000, got 1000000000000"),
        ("points", 100, "jobs[0].points: must be ≤ 99, got 100"),
        ("max_steps", 10**8, "jobs[0].max_steps: must be ≤ 10000000"),
    ],
)
def test_a_batch_config_count_above_its_bound_is_refused(tmp_path: Path, key: str, value: int, said: str) -> None:
    config = tmp_path / "batch.toml"
    config.write_text(f'[[jobs]]\nkind = "play"\nname = "p"\nplayers = ["tracker", "random"]\n{key} = {value}\n')
    refused(arena("batch", config, "--out", tmp_path / "out"), said)
    league = tmp_path / "league.toml"
    league.write_text('[[jobs]]\nkind = "pendulum"\nname = "l"\nplayers = ["mpc"]\nseeds = 10001\n')
    refused(arena("batch", league, "--out", tmp_path / "out"), "jobs[0].seeds: must be ≤ 10000")
    assert not (tmp_path / "out").exists()


def test_a_path_too_long_is_refused(tmp_path: Path) -> None:
    long = tmp_path / ("x" * 300 + ".db")
    refused(arena("tournament", *PAIR, "--db", long), "file name too long")
    refused(arena("results", long), "file name too long")


@pytest.mark.parametrize(
    ("content", "said"),
    [
        (b"workers = 1\n\xff\xfe\n", "is not UTF-8 text"),
        (b"x = " + b"[" * 5000 + b"]" * 5000 + b"\n", "nested too deep"),
    ],
    ids=["not-utf8", "nested"],
)
def test_a_batch_config_that_is_no_config_is_refused(tmp_path: Path, content: bytes, said: str) -> None:
    config = tmp_path / "batch.toml"
    config.write_bytes(content)
    refused(arena("batch", config, "--out", tmp_path / "out"), said)


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero")
def test_an_endless_batch_config_is_refused_without_reading_it_all() -> None:
    refused(arena("batch", "/dev/zero"), "larger than 1000000 bytes")


def test_more_workers_than_cores_is_allowed_with_a_warning(tmp_path: Path) -> None:
    workers = (os.cpu_count() or 1) + 1
    args = ["--agents", "random,tracker", "--games", "1", "--points", "1", "--max-steps", "200"]
    command = [*ARENA, "tournament", *args, "--workers", str(workers)]
    result = subprocess.run([*command, "--db", str(tmp_path / "t.db")], capture_output=True, text=True,
                            env=arena_environment(), cwd=ROOT, timeout=120, check=False)  # fmt: skip
    assert result.returncode == 0, result.stderr
    assert f"warning: --workers {workers} is more than the {workers - 1} cores here" in result.stderr


def test_minus_zero_sticky_resumes_the_tournament_of_zero(tmp_path: Path) -> None:
    db = tmp_path / "t.db"
    assert arena("tournament", *PAIR, "--sticky", "0.0", "--db", db).exit_code == 0
    again = arena("tournament", *PAIR, "--sticky", "-0.0", "--db", db)
    assert again.exit_code == 0 and "2 of 2 matches already played" in again.stdout, again.stdout


def test_a_q_table_is_checked_before_any_array_is_allocated(tmp_path: Path) -> None:
    forged = tmp_path / "forged.npz"
    header = {"descr": "<f8", "fortran_order": False, "shape": (800_000_000_000,)}  # 5.8 TiB
    buffer = io.BytesIO()
    numpy.lib.format.write_array_header_1_0(buffer, header)
    with zipfile.ZipFile(forged, "w", zipfile.ZIP_DEFLATED) as archive:
        archive.writestr("states.npy", buffer.getvalue())  # the header alone: a forged file needs no data
    refused(arena("play", f"ql@{forged}", "vs", "random", "--points", "1"), "declares 6400000000000 bytes")
    text = tmp_path / "table.txt"
    text.write_text("not a table\n")
    refused(arena("play", f"ql@{text}", "vs", "random", "--points", "1"), "not an .npz file")
    assert "allow_pickle" not in arena("play", f"ql@{text}", "vs", "random").stderr


def tampered(db: Path, statement: str, *values: object) -> Path:
    with sqlite3.connect(db) as connection:
        assert connection.execute(statement, values).rowcount == 1
    connection.close()
    return db


def rows(db: Path) -> list[tuple[object, ...]]:
    """The tournaments, matches and games a results file holds."""
    with sqlite3.connect(db) as connection:
        held = [
            row for table in ("tournament", "match", "game") for row in connection.execute(f"SELECT * FROM {table}")
        ]
    connection.close()
    return held


@pytest.fixture(scope="module")
def stored(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """One of each kind of run, each in its own real results file: a tournament, a pendulum league, a training."""
    folder = tmp_path_factory.mktemp("stored")
    made = {"tournament": folder / "t.db", "league": folder / "l.db", "training": folder / "train"}
    assert arena("tournament", *PAIR, "--db", made["tournament"]).exit_code == 0
    league = arena(*LEAGUE, "--db", made["league"])
    assert league.exit_code == 0, league.output
    train = arena("train", "ql", "--episodes", 1, "--points", 1, "--max-steps", 200, "--out", made["training"])
    assert train.exit_code == 0, train.output
    return made


@pytest.mark.parametrize(
    ("field", "value", "said"),
    [
        ("games", -3, "games must be at least 1, got -3"),
        ("rules.points_to_win", 10**5, "points_to_win must be at most 99"),
        ("games", "two", "games must be int, got 'two'"),
        ("rules.sticky", 2.5, "sticky must be a probability in [0, 1), got 2.5"),
        ("rules.timing", "sideways", "timing must be one of"),
        ("rules", "noop:30", "rules must be GameRules, got 'noop:30'"),
        ("rules.colour", "green", "rules must be a dict of points_to_win, max_steps, openings, sticky, timing"),
    ],
)
def test_a_tampered_tournament_config_is_one_line_and_never_used(tmp_path, stored, field, value, said) -> None:
    db = copy_of(stored["tournament"], tmp_path)
    tampered(db, f"UPDATE tournament SET config = json_set(config, '$.{field}', json(?))", json.dumps(value))
    before = rows(db)
    refused(arena("results", db), str(db), "tournament 1 does not fit", said)
    refused(arena("tournament", *PAIR, "--db", db), str(db), said)
    assert rows(db) == before


def test_a_tampered_training_config_is_one_line_and_never_resumed(tmp_path, stored) -> None:
    out = copy_of(stored["training"], tmp_path)
    tampered(out / "results.sqlite", "UPDATE training SET config = json_set(config, '$.episodes', -3)")
    refused(arena("train", "--resume", "--out", out), "training 1 does not fit", "episodes must be at least 1")


@pytest.mark.parametrize(
    ("statement", "said"),
    [
        ("UPDATE league_episode SET run = 3", "is of run 3, not of one of its 1 runs"),
        ("UPDATE league_episode SET run = -1", "is of run -1, not of one of its 1 runs"),
        ("UPDATE league_episode SET theta = x'0102'", "holds a θ of 2 bytes"),
        ("UPDATE league SET config = json_set(config, '$.seeds', 0)", "seeds must be at least 1"),
    ],
)
def test_a_tampered_league_row_is_one_line_and_never_used(tmp_path, stored, statement, said) -> None:
    db = tampered(copy_of(stored["league"], tmp_path), statement)
    refused(arena(*LEAGUE, "--db", db), str(db), said)


@pytest.mark.parametrize(
    ("opening", "said"),
    [
        ('{"moves": [[7, -1]]}', "a move is [right, left], each 0, 1 or 2, got [7, -1]"),
        ('{"noop_steps": 1e300}', "noop_steps must be a whole number"),
        ('{"noop_steps": 99999999999}', "noop_steps must be a whole number from 0 to 4000"),
        ('{"castle": 1}', "an opening is one of noop_steps, noop_frames or moves"),
        ("[1, 2]", "an opening is one of"),
    ],
)
def test_a_tampered_stored_opening_is_one_line_in_replay(tmp_path, stored, opening, said) -> None:
    db = tampered(
        copy_of(stored["tournament"], tmp_path),
        "UPDATE game SET opening = ? WHERE match_id = 1 AND game_index = 0",
        opening,
    )
    refused(arena("replay", db, "1/1"), str(db), "a game of match 1 has no opening", said)
    refused(arena("replay", db), said)


def test_a_file_where_the_checkpoints_folder_goes_is_one_line_and_nothing_is_written(tmp_path: Path) -> None:
    db, blocker = tmp_path / "t.db", tmp_path / "t.db.checkpoints"
    blocker.write_text("mine")
    args = ["--agents", "ql,random", "--games", 1, "--points", 1, "--max-steps", 200, "--workers", 1, "--db", db]
    refused(arena("tournament", *args, "--train", 1), str(blocker), "is in the way")
    assert blocker.read_text() == "mine" and sorted(tmp_path.iterdir()) == [blocker]


def test_a_path_under_a_file_says_the_file_is_no_folder(tmp_path: Path) -> None:
    blocker = tmp_path / "afile"
    blocker.write_text("mine")
    said = f"{blocker} is a file, not a directory"
    refused(arena("play", "tracker", "vs", "random", "--json", blocker / "out.json"), said)
    refused(arena("tournament", *PAIR, "--db", blocker / "sub" / "t.db"), said)
    assert blocker.read_text() == "mine"


def test_a_file_of_ten_thousand_tournaments_names_them_on_a_short_line(tmp_path: Path, stored) -> None:
    db = copy_of(stored["tournament"], tmp_path)
    with sqlite3.connect(db) as connection:
        connection.execute(
            "WITH RECURSIVE n(i) AS (SELECT 2 UNION ALL SELECT i + 1 FROM n WHERE i < 10000) INSERT INTO tournament"
            " (id, config, config_hash, started_at, arena_version, generation)"
            " SELECT i, config, config_hash, started_at, arena_version, i FROM n, tournament WHERE id = 1"
        )
    connection.close()
    shown = arena("results", db, "--tournament", 1)
    assert shown.exit_code == 0, shown.output
    line = next(line for line in shown.stdout.splitlines() if "holds tournaments" in line)
    assert len(line) < 200 and "1, 2, 3, 4, 5, …, 9996, 9997, 9998, 9999, 10000 (10000 in all)" in line, line


def test_a_number_too_large_for_a_float_is_said_to_be_too_large_and_shown_shortened() -> None:
    digits = "1" * 100_000
    played = arena("play", f"tracker(deadzone={digits})", "vs", "random")
    refused(played, f"the number {'1' * 40}…{'1' * 40} (100000 characters) is too large")
    for option in ("--sticky", "--act-timeout"):
        refusal = arena("play", "tracker", "vs", "random", option, digits)
        assert refusal.exit_code == 2 and "Traceback" not in refusal.output
        assert "is too large" in refusal.stderr and "inf" not in refusal.stderr and len(refusal.stderr) < 2000


@pytest.mark.parametrize(
    ("line", "said"),
    [
        ("act_timeout = -1", "act_timeout: must be ≥ 0.0, got -1"),
        ("match_timeout = 1e9", "match_timeout: must be ≤ 604800.0, got 1000000000.0"),
        ("act_timeout = inf", "act_timeout: input should be a finite number"),
        ("match_timeout = '5'", "match_timeout: input should be a valid number"),
    ],
)
def test_a_batch_config_time_limit_out_of_its_bounds_is_refused(tmp_path: Path, line: str, said: str) -> None:
    config = tmp_path / "batch.toml"
    config.write_text(f'{line}\n[[jobs]]\nkind = "play"\nname = "p"\nplayers = ["tracker", "random"]\n')
    refused(arena("batch", config, "--out", tmp_path / "out"), said)
    assert not (tmp_path / "out").exists()
