"""The ``arena`` CLI: real matches, JSON and video output, and one-line errors with exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys

import cv2
import pytest

from tests.helpers import arena

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses


def test_play_against_the_cpu_writes_json_with_both_players_points(tmp_path):
    out = tmp_path / "out.json"
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "arena.cli.app",
            "play",
            "tracker",
            "vs",
            "cpu",
            "--games",
            "1",
            "--seed",
            "0",
            "--points",
            "3",
            "--json",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    game = json.loads(out.read_text())["match"]["games"][0]
    assert max(game["points"].values()) == 3 and set(game["points"]) == {"right", "left"}
    assert game["game_reward"]["right"] == game["points"]["right"] - game["points"]["left"]


def test_play_prints_a_table_of_games_and_records_video(tmp_path):
    video = tmp_path / "match.mp4"
    result = arena(
        "play", "tracker", "vs", "random", "--games", "2", "--seed", "0", "--points", "2", "--video", str(video)
    )
    assert result.exit_code == 0, result.output
    assert "game reward" in result.output and "mean" in result.output
    capture = cv2.VideoCapture(str(video))
    assert capture.isOpened() and capture.get(cv2.CAP_PROP_FRAME_COUNT) > 50
    capture.release()


def test_cpu_given_first_is_moved_to_the_left_paddle():
    result = arena("play", "cpu", "vs", "tracker", "--points", "1")
    assert result.exit_code == 0 and "sides swapped" in result.output


def test_agents_lists_players_and_their_parameters():
    result = arena("agents")
    assert result.exit_code == 0 and "tracker" in result.output and "deadzone" in result.output


@pytest.mark.parametrize(
    "args, message",
    [
        (["play", "trakcer", "vs", "cpu"], "did you mean tracker"),
        (["play", "tracker(x", "vs", "cpu"], "malformed agent spec"),
        (["play", "tracker", "vs", "cpu", "--games", "0"], "--games must be at least 1"),
        (["play", "tracker", "against", "cpu"], "expected 'A vs B'"),
        (["play", "tracker", "vs", "cpu", "--json", "/nonexistent/dir/out.json"], "does not exist"),
        (["play", "cpu", "vs", "cpu"], "cannot play itself"),
        (["play", "tracker(speed=3)", "vs", "cpu"], "no parameter 'speed'"),
        (["agents", "--env", "chess"], "unknown env"),
    ],
)
def test_bad_input_is_one_line_and_exit_code_2(args, message):
    result = arena(*args)
    assert result.exit_code == 2
    assert message in result.output
    assert "Traceback" not in result.output and len(result.output.strip().splitlines()) == 1


def test_existing_results_are_not_overwritten(tmp_path):
    out = tmp_path / "out.json"
    out.write_text("earlier results")
    result = arena("play", "tracker", "vs", "random", "--points", "1", "--json", str(out))
    assert result.exit_code == 2 and "--overwrite" in result.output
    assert out.read_text() == "earlier results"
