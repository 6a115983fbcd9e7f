"""The paper's perception against the emulator's ground truth (RAM) and on hand-made frames."""

from __future__ import annotations

import numpy as np
import pytest

from arena.worlds.pong.observation import FRAME_SHAPE
from arena.worlds.pong.perception import BALL_VALUE, CROP_TOP, GRID, PongPerception, estimate_velocity
from tests.perception_truth import ball_errors


@pytest.mark.slow
def test_ball_position_matches_ram_on_both_sides():
    """≥ 95 % of on-screen frames within 1 grid unit of RAM, for the right and the (mirrored) left player."""
    for side, errors in ball_errors(steps=2500, seed=3).items():
        assert errors.size > 300, f"too few frames with the ball on screen for {side}"
        within = np.mean(errors <= 1.0)
        assert within >= 0.95, f"{side}: only {within:.1%} of frames within 1 grid unit of RAM"


def blank_frame() -> np.ndarray:
    frame = np.zeros(FRAME_SHAPE, np.uint8)
    frame[..., 0] = 144
    return frame


def frame_with_ball(column: int, row: int) -> np.ndarray:
    frame = blank_frame()
    top, left = CROP_TOP + 2 * row, 2 * column
    frame[top : top + 4, left : left + 2, 0] = BALL_VALUE
    return frame


def test_blank_frames_are_normal_and_ball_is_then_found_with_a_velocity():
    perception = PongPerception(seed=0)
    perception.update(blank_frame())
    assert not perception.features("right").ball_visible
    for step in range(3):
        perception.update(frame_with_ball(40 - 2 * step, 20 + step))
    right, left = perception.features("right"), perception.features("left")
    assert right.ball_visible and left.ball_visible
    assert right.ball_vx == pytest.approx(2.0) and left.ball_vx == pytest.approx(-2.0)  # moving right: at right
    assert right.ball_vy == pytest.approx(-1.0)  # rows grow downwards, y grows up
    assert right.ball_x == GRID - 1 - 36 and left.ball_x == 36  # a 2-px ball is one grid column wide
    assert perception.full_scans == 2  # the blank frame and the first sighting; then the window


def test_velocity_noise_has_the_variance_of_the_two_differences_and_impacts_use_the_latest():
    rng = np.random.default_rng(0)
    samples = np.array([estimate_velocity([(0, 0), (1, 0), (4, 0)], rng)[0] for _ in range(4000)])
    assert samples.mean() == pytest.approx(2.0, abs=0.1)  # mean of the differences 1 and 3
    assert samples.var() == pytest.approx(1.0, rel=0.1)  # var([1, 3]) = 1
    assert estimate_velocity([(0, 0), (2, 3), (4, 1)], rng)[1] == -2  # y bounced: the latest difference
    assert estimate_velocity([(5, 5)], rng) == (0.0, 0.0)
