"""The pendulum's second actuator, the authors' published code's (``actuator="authors"``): ±125 N bang-bang
force, 450-step episodes, a seeded angle kick every step; the players built for it, the league and the CLI
that pass it on, and the speed servo left as it was."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from agents import registry
from agents.mpc.cartpole_qp import CartPoleQP, linearise
from agents.spec import parse_spec
from agents.tasks.pendulum import PendulumHandover, PendulumInput, PendulumState
from arena.cli.app import app
from arena.worlds.pendulum.env import ENV_ID, CartPendulum
from arena.worlds.pendulum.physics import AUTHORS_KICK, RAD, integrate, integrate_force, is_violation
from tests.helpers import runner
from tournaments.competitions.league import LeagueError, league_config, on_actuator, run_league
from tournaments.results.configs import LeagueConfig
from tournaments.results.store import ResultStore


def observation(theta: float, rate: float = 0.0, x: float = 0.0, speed: float = 0.0) -> np.ndarray:
    return np.array([theta, rate, x, speed], dtype=np.float32)


def play(env: CartPendulum, actions: list[int], seed: int) -> list[np.ndarray]:
    """The observations of a seeded episode under a fixed action sequence."""
    first, _ = env.reset(seed=seed)
    return [first] + [env.step(action)[0] for action in actions]


def test_the_authors_actuator_pushes_the_cart_with_plus_or_minus_125_newtons_and_kicks_theta():
    env = CartPendulum(actuator="authors")
    assert env.action_space == gym.spaces.Discrete(2) and env.levels == (-125.0, 125.0) and env.speeds == ()
    env.reset(seed=0)
    kicks = []
    for action, force in ((0, -125.0), (1, 125.0)) * 50:
        start = env.state = (0.2, -0.3, 181.0 * RAD, 0.4)
        pushed = integrate_force(start, force, env.friction)
        env.step(action)
        assert env.state[0] == pushed[0] and env.state[1] == pushed[1] and env.state[3] == pushed[3]
        kicks.append(env.state[2] - pushed[2])
    assert max(map(abs, kicks)) <= AUTHORS_KICK and max(map(abs, kicks)) > 0.8 * AUTHORS_KICK
    assert min(kicks) < 0 < max(kicks)  # U(−0.0025, 0.0025) rad, mainPendulum.py's kick


def test_the_authors_episodes_last_450_steps():
    env = CartPendulum(actuator="authors")
    env.reset(seed=1)
    for step in range(1, 451):
        _, reward, terminated, truncated, info = env.step(step % 2)
        assert reward in (1.0, -1.0) and not terminated
        assert truncated == (step == 450)
    assert info["steps"] == 450 and CartPendulum(actuator="authors", max_steps=30).max_steps == 30


def test_the_kicks_are_seeded_the_same_seed_gives_the_same_episode():
    actions = [step % 2 for step in range(200)]
    first = play(CartPendulum(actuator="authors"), actions, seed=5)
    again = play(CartPendulum(actuator="authors"), actions, seed=5)
    other = play(CartPendulum(actuator="authors"), actions, seed=6)
    assert all(np.array_equal(a, b) for a, b in zip(first, again, strict=True))
    assert not np.array_equal(first[1:], other[1:])
    # the kick is the only randomness after the start: the same start with the kick drawn differently differs
    unkicked = CartPendulum(actuator="authors")
    unkicked.reset(seed=5)
    unkicked.kick = 0.0
    assert not np.array_equal(first[-1], [unkicked.step(a)[0] for a in actions][-1])


def test_the_authors_actuator_passes_gymnasiums_env_checker():
    check_env(CartPendulum(actuator="authors"), skip_render_check=True)
    env = gym.make(ENV_ID, actuator="authors", render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    env.close()


def test_the_speed_servo_is_the_default_and_is_not_kicked():
    env = CartPendulum()
    assert (env.actuator, env.max_steps, env.levels, env.kick) == ("speed", 1000, env.speeds, 0.0)
    assert env.speeds == (-2.0, -1.0, 0.0, 1.0, 2.0)
    env.reset(seed=0)
    start = env.state
    env.step(3)
    assert env.state == integrate(start, 1.0, env.speed_gain, env.friction)
    with pytest.raises(ValueError, match="actuator"):
        CartPendulum(actuator="torque")


def test_the_players_tasks_act_with_the_two_forces():
    state = PendulumState(actuator="authors")
    assert (state.n_actions, state.state_dim, state.stay) == (2, 2, 0)
    assert state.state(observation(180.5, 7.0, 3.0, 1.5)) == (7, 7)  # no speed level: a force sets none
    assert PendulumInput(actuator="authors").n_actions == 2
    rule = PendulumHandover(actuator="authors")
    assert rule.model_action(observation(136.0)) is None
    assert rule.model_action(observation(135.0)) == 0 and rule.model_action(observation(225.0)) == 1  # −/+125 N
    for spec in ("ql", "mprl", "mprl(controller=mpc)", "mpc"):
        agent = registry.create(on_actuator(parse_spec(f"{spec}@fresh"), "authors"), world="pendulum")
        agent.reset(0)
        assert {agent.act(observation(theta, rate)) for theta in (130, 180, 230) for rate in (-50, 50)} <= {0, 1}


def test_the_rule_pushes_a_slowly_falling_pole_back_into_the_band_with_the_force():
    env, task = CartPendulum(actuator="authors"), PendulumHandover(actuator="authors")
    state, steps = (0.0, 0.0, 134.0 * RAD, -50.0 * RAD), 0
    while (action := task.model_action(observation(state[2] / RAD, state[3] / RAD, state[0], state[1]))) is not None:
        state, steps = env.advance(state, env.levels[action]), steps + 1
        assert steps < 20
    assert steps > 0 and not is_violation(state[2] / RAD)


def test_the_mpc_has_a_force_model_and_balances_the_authors_pendulum():
    env = CartPendulum(actuator="authors")
    a, b = linearise(env)
    assert max(abs(np.linalg.eigvals(a))) > 1.02 and b[1, 0] > 0 and b[3, 0] < 0  # per newton
    assert b[1, 0] == pytest.approx(0.01 * 1.0 / (0.711 + 0.209 - 0.209**2 * 0.326**2 / (0.006 + 0.209 * 0.326**2)))
    qp = CartPoleQP(env)
    assert qp.scale == 125.0 and qp.max_command == 1.0
    assert qp.speed(observation(140.0, -100.0)) == pytest.approx(-125.0, abs=1.0)  # saturated, in newtons
    agent = registry.create("mpc(actuator=authors)", world="pendulum")
    obs, _ = env.reset(seed=0)
    agent.reset(0)
    band = 0
    for _ in range(450):
        obs, reward, _, truncated, info = env.step(agent.act(obs))
        band += reward > 0
    assert truncated and info["violations"] == 0 and info["falls"] == 0 and band > 400
    assert agent.stats()["qp_fallbacks"] == 0


def test_a_league_plays_the_authors_actuator_for_every_player(tmp_path):
    config = league_config(["mprl", "ql", "mpc"], 1, 1, 0, 450, "authors")
    assert config.actuator == "authors" and config.agents == ("mprl", "ql", "mpc")
    with ResultStore(tmp_path / "league.db") as store:
        result = run_league(config, store)
    assert all(e.steps == 450 for p in result.players for e in p.episodes)
    assert result.player("mpc").violations == 0
    assert result.player("ql").episodes[0].stats["q_states"] > 0


def test_the_speed_servo_is_the_leagues_default_actuator():
    speed = league_config(["mpc"], 1, 1, 0, 10, "speed")
    assert speed == league_config(["mpc"], 1, 1, 0, 10) == LeagueConfig(("mpc",), 1, 1, 0, 10)
    assert speed.actuator == "speed" and speed.to_dict()["actuator"] == "speed"  # stored as what it is
    assert league_config(["mpc"], 1, 1, 0, 10, "authors").digest() != speed.digest()
    assert LeagueConfig.from_dict({"agents": ["mpc"], "episodes": 1, "seeds": 1, "seed": 0, "max_steps": 10}) == speed


def test_the_actuator_is_the_leagues_not_a_specs():
    with pytest.raises(LeagueError, match="actuator is the league's"):
        league_config(["ql(actuator=authors)"], 1, 1, 0, 10, "authors")
    with pytest.raises(LeagueError, match="actuator is one of"):
        league_config(["ql"], 1, 1, 0, 10, "torque")
    assert on_actuator(parse_spec("ql(alpha=0.5)@fresh"), "speed") == parse_spec("ql(alpha=0.5)@fresh")
    assert str(on_actuator(parse_spec("ql(alpha=0.5)@fresh"), "authors")) == "ql(actuator=authors,alpha=0.5)@fresh"


@pytest.mark.slow
def test_arena_pendulum_plays_the_authors_actuator():
    args = ["pendulum", "--actuator", "authors", "--agents", "mprl,ql,mpc", "--episodes", "2", "--seeds", "1"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    assert "2 episodes × 1 seeds of 450 steps" in result.output and "actuator authors" in result.output
    bad = runner.invoke(app, ["pendulum", "--actuator", "torque", "--episodes", "1", "--seeds", "1"])
    assert bad.exit_code == 2 and "--actuator is one of speed, authors" in bad.output


def test_the_force_effect_near_upright_is_the_documented_one():
    """The docstring's numbers: one step of 125 N changes θ̇ by about 229°/s and θ by about 2.3°."""
    pushed = integrate_force((0.0, 0.0, math.pi, 0.0), 125.0)
    assert pushed[3] / RAD == pytest.approx(-229.0, abs=0.5)
    assert (pushed[2] - math.pi) / RAD == pytest.approx(-2.29, abs=0.01)
