"""The Pong envs: PettingZoo and Gymnasium API checks, the action mapping, auto-serve, the egocentric
mirror, frame skip and the end-of-game rules, all on the real emulator."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

from agents.scripted.tracker import TrackerPlayer
from arena.worlds.pong.actions import DOWN, STAY, UP
from arena.worlds.pong.observation import PADDLE_RGB, egocentric_frame
from arena.worlds.pong.perception import PADDLE_VALUE, PongFeatures
from arena.worlds.pong.scoreboard import Scoreboard
from arena.worlds.pong.two_player import PongArena
from arena.worlds.pong.vs_cpu import PongVsCPU

RAM_BALL_AND_PADDLES = [49, 50, 51, 54]


def test_arena_passes_the_pettingzoo_parallel_api_test():
    env = PongArena(obs_type="dict", max_cycles=300)
    parallel_api_test(env, num_cycles=300)
    env.close()


def test_cpu_env_passes_the_gymnasium_env_checker(cpu_env):
    check_env(cpu_env, skip_render_check=True)


def test_both_envs_give_a_player_the_same_interface(arena_env, cpu_env):
    assert cpu_env.observation_space == arena_env.observation_space("right") == arena_env.observation_space("left")
    assert cpu_env.action_space == arena_env.action_space("left")


def move(env: PongArena, right: int, left: int, steps: int) -> dict:
    for _ in range(steps):
        observations, *_ = env.step({"right": right, "left": left})
    return observations


@pytest.mark.parametrize("side", ["right", "left"])
def test_up_moves_the_own_paddle_up_and_down_moves_it_down_on_either_side(arena_env, side):
    arena_env.reset(seed=0)
    other = "left" if side == "right" else "right"

    def paddle_y(action: int) -> float:
        observations = move(arena_env, **{side: action, other: STAY}, steps=8)
        return PongFeatures.from_array(observations[side]["features"]).paddle_y

    start = paddle_y(STAY)
    top = paddle_y(UP)
    assert top > start + 3
    assert paddle_y(DOWN) < top - 3


def test_auto_serve_does_not_change_rally_physics():
    """From the same mid-rally state, the auto-serving arena and one that only ever sends the plain moves
    (NOOP, RIGHT, LEFT) give the same frames and ball and paddle RAM, step by step, through paddle hits,
    until the point ends."""
    served, plain = PongArena(obs_type="dict"), PongArena(obs_type="dict", serve=False)
    observations, _ = served.reset(seed=1)
    plain.reset(seed=1)
    players = {"right": TrackerPlayer(), "left": TrackerPlayer(deadzone=4.0)}
    for _ in range(40):  # the ball is served and in play
        observations, *_ = served.step({side: player.act(observations[side]) for side, player in players.items()})
    plain.restore_state(served.clone_state())
    bounces, steps, previous_vx = 0, 0, 0.0
    while True:
        actions = {side: player.act(observations[side]) for side, player in players.items()}
        observations, rewards, *_ = served.step(actions)
        plain_observations, plain_rewards, *_ = plain.step(actions)
        assert np.array_equal(observations["right"]["pixels"], plain_observations["right"]["pixels"])
        served_ram, plain_ram = served.ale.getRAM(), plain.ale.getRAM()
        assert np.array_equal(served_ram[RAM_BALL_AND_PADDLES], plain_ram[RAM_BALL_AND_PADDLES])
        assert rewards == plain_rewards
        vx = observations["right"]["features"][2]
        bounces += vx * previous_vx < 0
        previous_vx, steps = vx, steps + 1
        if rewards["right"] != 0 or steps > 3000:
            break
    assert steps > 60 and bounces >= 2, "the rally should include paddle hits"
    served.close()
    plain.close()


def test_left_player_sees_the_mirrored_frame_with_paddle_colours_swapped():
    env = PongArena(obs_type="dict", render_mode="rgb_array")
    env.reset(seed=0)
    observations = move(env, UP, DOWN, 40)
    frame = env.render()
    left = observations["left"]["pixels"]
    expected = frame[:, ::-1].copy()  # the whole-frame reference of the banded fast path
    red = expected[..., 0]
    own, other = red == PADDLE_VALUE["left"], red == PADDLE_VALUE["right"]
    expected[own], expected[other] = PADDLE_RGB["right"], PADDLE_RGB["left"]
    assert own.any() and other.any()
    assert np.array_equal(left, expected)
    assert np.array_equal(egocentric_frame(left, "right"), left)
    assert np.array_equal(observations["right"]["pixels"], frame)
    env.close()


def test_frame_skip_repeats_the_action_and_sums_the_rewards():
    fast, slow = PongArena(obs_type="dict", frame_skip=4), PongArena(obs_type="dict", frame_skip=1)
    fast.reset(seed=5)
    slow.reset(seed=5)
    fast_total = slow_total = 0.0
    for _ in range(250):
        _, reward, *_ = fast.step({"right": UP, "left": STAY})
        fast_total += reward["right"]
        for _ in range(4):
            _, reward, *_ = slow.step({"right": UP, "left": STAY})
            slow_total += reward["right"]
    assert np.array_equal(fast.ale.getRAM(), slow.ale.getRAM())
    assert fast_total == slow_total != 0
    fast.close()
    slow.close()


def test_a_game_ends_at_points_to_win_and_reports_the_score():
    env = PongArena(obs_type="dict", points_to_win=2)
    env.reset(seed=0)
    for _ in range(5000):
        _, _, terminations, truncations, infos = env.step({"right": STAY, "left": UP})
        if terminations["right"]:
            break
    assert terminations == {"right": True, "left": True} and not truncations["right"]
    assert max(infos["right"]["points"], infos["right"]["opponent_points"]) == 2
    assert infos["left"]["points"] == infos["right"]["opponent_points"]
    assert not infos["right"]["truncated_by_step_cap"] and env.agents == []
    env.close()


def test_the_step_cap_truncates_and_says_so(cpu_env):
    env = PongVsCPU(obs_type="dict", max_steps=50)
    env.reset(seed=0)
    for step in range(1, 51):
        _, _, terminated, truncated, info = env.step(STAY)
        assert truncated == (step == 50) and not terminated
    assert info["truncated_by_step_cap"] and info["steps"] == 50
    env.close()


def test_invalid_configuration_is_refused():
    with pytest.raises(ValueError):
        PongArena(points_to_win=0)
    with pytest.raises(ValueError):
        PongArena(frame_skip=0)


def test_a_step_counts_at_most_one_point_whatever_the_emulator_reports():
    board = Scoreboard(points_to_win=21, max_steps=100)
    assert board.record(9.0) == 1.0 and board.points == {"right": 1, "left": 0}  # a ROM score reset, seen vs cpu
    assert board.record(-1.0) == -1.0 and board.record(0.0) == 0.0
    assert board.points == {"right": 1, "left": 1} and board.steps == 3
