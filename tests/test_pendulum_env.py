"""The cart-pendulum env: physics sanity, the paper's reward and safety accounting, Gymnasium conformance."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from arena.worlds.pendulum.env import ENV_ID, CartPendulum
from arena.worlds.pendulum.physics import (
    AUTHORS_MAX_STEPS,
    DEFAULT_MAX_STEPS,
    POLE_ML,
    RAD,
    TOTAL_MASS,
    energy,
    integrate,
)

ZERO_SPEED = 2  # the middle of the five default speed levels


def momentum(state) -> float:
    """Horizontal momentum of the cart-pole; conserved (up to the integrator) when no horizontal force acts."""
    _, x_dot, theta, theta_dot = state
    return TOTAL_MASS * x_dot - POLE_ML * math.cos(theta) * theta_dot


def test_hanging_pole_stays_down_with_the_cart_held_still():
    state = (0.0, 0.0, 5 * RAD, 0.0)
    angles = []
    for _ in range(1000):
        state = integrate(state, 0.0, speed_gain=50.0)
        angles.append(state[2] / RAD)
    assert max(map(abs, angles)) <= 5.5
    assert min(angles) < -4  # it swings rather than sticking


def test_upright_is_an_unstable_equilibrium():
    state = (0.0, 0.0, math.pi, 0.0)
    for _ in range(500):
        state = integrate(state, 0.0, speed_gain=50.0)
    assert state[2] == pytest.approx(math.pi, abs=1e-9)
    nudged, steps = (0.0, 0.0, math.pi + 0.5 * RAD, 0.0), 0
    while abs(nudged[2] / RAD - 180) <= 45 and steps < 1000:
        nudged, steps = integrate(nudged, 0.0, speed_gain=50.0), steps + 1
    assert steps < 150  # half a degree grows past 45° within 1.5 s


def test_energy_and_momentum_are_conserved_without_friction_or_input():
    state = (0.0, 0.5, 150 * RAD, 2.0)
    start_energy, start_momentum = energy(state), momentum(state)
    energies = []
    for _ in range(100):
        state = integrate(state, 0.0, speed_gain=0.0, friction=0.0)
        energies.append(energy(state))
    assert max(abs(e - start_energy) for e in energies) < 0.03  # semi-implicit Euler: bounded error
    assert momentum(state) == pytest.approx(start_momentum, abs=0.05)
    assert abs(state[2] / RAD - 150) > 20  # and the pole really moved


def test_friction_takes_energy_out():
    state = (0.0, 1.0, 170 * RAD, 0.0)
    start = energy(state)
    for _ in range(30):
        state = integrate(state, 0.0, speed_gain=0.0, friction=5.0)
    assert energy(state) < start - 0.01


def test_reward_violations_and_falls_on_a_scripted_angle_sequence():
    env = CartPendulum(speed_gain=0.0, friction=0.0, max_steps=50)
    env.reset(seed=0)
    script = [180.0, 176.0, 174.0, 186.0, 150.0, 134.0, 226.0, 120.0, 89.0, 180.0, 271.0]
    expected_reward = [1, 1, -1, -1, -1, -1, -1, -1, -1, 1, -1]
    expected_violation = [False] * 5 + [True, True, True, True, False, True]
    expected_fall = [False] * 8 + [True, False, True]
    for index, theta in enumerate(script):
        env.state = (0.0, 0.0, theta * RAD, 0.0)  # one step moves θ by < 0.2°
        observation, reward, terminated, truncated, info = env.step(ZERO_SPEED)
        assert (reward, info["violation"], info["fell"]) == (
            expected_reward[index],
            expected_violation[index],
            expected_fall[index],
        ), theta
        assert info["theta"] == pytest.approx(theta, abs=0.2)
        assert not terminated and not truncated
        if info["fell"]:
            assert abs(observation[0] - 180) <= 10 and observation[2] == 0  # put back near upright
    assert info["violations"] == sum(expected_violation) and info["falls"] == 2 and info["steps"] == len(script)


def test_episodes_have_a_fixed_length_and_seeded_starts():
    env = CartPendulum(max_steps=300)
    first, _ = env.reset(seed=7)
    again, _ = CartPendulum().reset(seed=7)
    other, _ = env.reset(seed=8)
    assert np.array_equal(first, again) and not np.array_equal(first, other)
    assert 170 <= first[0] <= 190 and abs(first[1]) <= 10 and first[2] == 0 and first[3] == 0
    env.reset(seed=7)
    for step in range(1, 301):
        _, _, terminated, truncated, info = env.step(4)  # full speed right: the pole falls, again and again
        assert not terminated
        assert truncated == (step == 300)
    assert info["falls"] >= 1 and info["violations"] > 0


def test_passes_gymnasiums_env_checker_and_renders():
    env = gym.make(ENV_ID, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    env.reset(seed=0)
    frame = env.render()
    assert frame.shape == (400, 600, 3) and frame.dtype == np.uint8
    assert (frame != 255).any()
    assert CartPendulum().render() is None
    env.close()


def test_the_spec_caps_an_episode_where_the_env_does():
    """The registered cap is the default env's own, so Gymnasium's TimeLimit and the env truncate on the same
    step; the authors' actuator's shorter episodes end by the env's own cap."""
    for kwargs, steps in (({}, DEFAULT_MAX_STEPS), ({"actuator": "authors"}, AUTHORS_MAX_STEPS)):
        env = gym.make(ENV_ID, **kwargs)
        assert env.spec.max_episode_steps == DEFAULT_MAX_STEPS and env.unwrapped.max_steps == steps
        env.reset(seed=0)
        for step in range(1, steps + 1):
            *_, terminated, truncated, info = env.step(0)
            assert not terminated and truncated == (step == steps)
        assert info["steps"] == steps


def test_bad_configuration_is_refused():
    with pytest.raises(ValueError):
        CartPendulum(n_speeds=1)
    with pytest.raises(ValueError):
        CartPendulum(render_mode="human")


def test_dynamics_are_mirror_symmetric():
    state, mirrored = (0.3, 0.5, 2.9, 1.2), (-0.3, -0.5, 2 * math.pi - 2.9, -1.2)
    for _ in range(50):
        state, mirrored = integrate(state, 1.0, 50.0), integrate(mirrored, -1.0, 50.0)
    assert mirrored == pytest.approx((-state[0], -state[1], 2 * math.pi - state[2], -state[3]), abs=1e-9)
