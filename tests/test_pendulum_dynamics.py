"""The pendulum's second set of equations, the authors' published code's (``dynamics="authors"``): their θ = π
is the hanging, stable equilibrium, where the inverted dynamics' θ = π is upright and unstable; the league
and the CLI that pass the option on, the players left as they are, and the default left as it was."""

from __future__ import annotations

import json
import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from agents import registry
from agents.mpc.cartpole_qp import linearise
from agents.tasks.pendulum import PendulumHandover
from arena.cli.app import app
from arena.worlds.pendulum.env import ENV_ID, CartPendulum
from arena.worlds.pendulum.physics import (
    DT,
    FRICTION,
    GRAVITY,
    HALF_LENGTH,
    POLE_MASS,
    RAD,
    TOTAL_MASS,
    integrate,
    integrate_force,
)
from tests.helpers import runner
from tournaments.competitions.league import LeagueError, league_config, run_league
from tournaments.results.configs import LeagueConfig
from tournaments.results.store import ResultStore

ZERO_SPEED = 2  # the speed servo's 0 m/s: the cart held still
POLE_COLOUR = (30, 120, 200)  # the pole inside the safe region, as the env draws it


def unforced(dynamics: str, start: float, steps: int) -> list[float]:
    """θ (radians) of the cart-pole of ``dynamics`` started at rest at ``start``, no force on the cart."""
    state, angles = (0.0, 0.0, start, 0.0), []
    for _ in range(steps):
        state = integrate_force(state, 0.0, FRICTION, dynamics)
        angles.append(state[2])
    return angles


def test_the_authors_pi_is_a_stable_equilibrium_and_the_inverted_pi_is_not():
    kick = 3 * RAD
    authors = unforced("authors", math.pi + kick, 500)
    assert max(abs(theta - math.pi) for theta in authors) <= kick  # it never swings further than it started
    assert min(authors) < math.pi < authors[0]  # it swings back through π
    assert abs(authors[-1] - math.pi) < 0.01 * kick  # and settles there within 5 s (the pivot's friction)
    inverted = unforced("inverted", math.pi + kick, 500)
    assert max(abs(theta - math.pi) for theta in inverted) > 45 * RAD  # it falls away


def test_the_authors_hanging_pole_needs_no_controller_in_the_env():
    """Through the registered env: with the cart held still the authors' pole never leaves the safe band,
    the inverted one falls again and again."""
    counts = {}
    for dynamics in ("authors", "inverted"):
        env = gym.make(ENV_ID, dynamics=dynamics)
        env.reset(seed=3)
        for _ in range(1000):
            _, _, _, truncated, info = env.step(ZERO_SPEED)
        assert truncated
        counts[dynamics] = (info["violations"], info["falls"])
        env.close()
    assert counts["authors"] == (0, 0)
    assert counts["inverted"][1] >= 5


def test_the_authors_equations_are_their_cart_pole_form():
    """One step from the hanging pole against the equations written out by hand: the 4/3 rod, the force
    entering θ̈ with the sign opposite to the inverted dynamics', and the friction at the pivot."""
    reach = HALF_LENGTH * (4 / 3 - POLE_MASS / TOTAL_MASS)  # l·(4/3 − m·c²/(M + m)) at c = −1
    theta_acc = (125.0 / TOTAL_MASS) / reach  # −c·p with p = F/(M + m)
    x_acc = 125.0 / TOTAL_MASS + POLE_MASS * HALF_LENGTH * theta_acc / TOTAL_MASS
    pushed = integrate_force((0.0, 0.0, math.pi, 0.0), 125.0, FRICTION, "authors")
    assert pushed[3] == pytest.approx(DT * theta_acc, rel=1e-12) and pushed[3] > 0
    assert pushed[1] == pytest.approx(DT * x_acc, rel=1e-12)
    assert integrate_force((0.0, 0.0, math.pi, 0.0), 125.0, FRICTION, "inverted")[3] < 0
    spinning = integrate_force((0.0, 0.7, math.pi, 1.0), 0.0, FRICTION, "authors")
    assert spinning[3] - 1.0 == pytest.approx(-DT * FRICTION / (POLE_MASS * HALF_LENGTH) / reach, rel=1e-12)
    assert spinning[1] - 0.7 == pytest.approx(POLE_MASS * HALF_LENGTH * (spinning[3] - 1.0) / TOTAL_MASS, rel=1e-9)
    # gravity: off π it pulls the pole back, g·sin θ against θ − π
    off = integrate_force((0.0, 0.0, math.pi + 0.1, 0.0), 0.0, FRICTION, "authors")
    reach_off = HALF_LENGTH * (4 / 3 - POLE_MASS * math.cos(math.pi + 0.1) ** 2 / TOTAL_MASS)
    assert off[3] == pytest.approx(DT * GRAVITY * math.sin(math.pi + 0.1) / reach_off, rel=1e-12) and off[3] < 0


def test_both_actuators_drive_the_authors_equations():
    for actuator, command in (("speed", 1.0), ("authors", 125.0)):
        env = CartPendulum(actuator=actuator, dynamics="authors")
        env.reset(seed=0)
        env.kick = 0.0
        start = env.state
        env.step(env.levels.index(command))
        if actuator == "speed":
            assert env.state == integrate(start, command, env.speed_gain, env.friction, "authors")
        else:
            assert env.state == integrate_force(start, command, env.friction, "authors")


def test_the_inverted_dynamics_are_the_default_and_unchanged():
    env, inverted = CartPendulum(), CartPendulum(dynamics="inverted")
    assert env.dynamics == "inverted" and CartPendulum(actuator="authors").dynamics == "inverted"
    env.reset(seed=4)
    start = env.state
    env.step(3)
    assert env.state == integrate(start, 1.0, env.speed_gain, env.friction)  # the call without dynamics
    env.reset(seed=4)
    inverted.reset(seed=4)
    for action in (0, 4, 1, 3) * 25:
        assert np.array_equal(env.step(action)[0], inverted.step(action)[0])


def test_bad_dynamics_are_refused():
    with pytest.raises(ValueError, match="dynamics must be one of inverted, authors"):
        CartPendulum(dynamics="upright")
    with pytest.raises(ValueError, match="dynamics"):
        gym.make(ENV_ID, dynamics="hanging")
    with pytest.raises(LeagueError, match="the dynamics are one of inverted, authors, not 'hanging'"):
        league_config(["ql"], 1, 1, 0, 10, "speed", "hanging")
    bad = runner.invoke(app, ["pendulum", "--dynamics", "hanging", "--episodes", "1", "--seeds", "1"])
    assert bad.exit_code == 2 and "--dynamics is one of inverted, authors, not 'hanging'" in bad.output
    assert "Traceback" not in bad.output


def test_the_authors_dynamics_pass_gymnasiums_env_checker_and_render_the_pole_hanging():
    rows = {}
    for dynamics in ("authors", "inverted"):
        env = gym.make(ENV_ID, dynamics=dynamics, actuator="authors", render_mode="rgb_array")
        check_env(env.unwrapped, skip_render_check=False)
        env.reset(seed=0)
        frame = env.render()
        rows[dynamics] = np.nonzero((frame == POLE_COLOUR).all(axis=2))[0]
        env.close()
    # the pole is drawn from the pivot 15 px above the cart's track: below it in the authors' (track at
    # y = 100, pivot at 85), above it in the inverted (track at y = 300, pivot at 285)
    assert rows["authors"].min() >= 80 and rows["authors"].max() > 180
    assert rows["inverted"].max() <= 290 and rows["inverted"].min() < 190


def test_the_inverted_pole_is_the_leagues_default_dynamics():
    inverted = league_config(["mpc"], 1, 1, 0, 10, "speed", "inverted")
    assert inverted == league_config(["mpc"], 1, 1, 0, 10) == LeagueConfig(("mpc",), 1, 1, 0, 10)
    assert inverted.dynamics == "inverted"
    authors = league_config(["mpc"], 1, 1, 0, 10, "authors", "authors")
    assert authors.dynamics == "authors" and authors.digest() != league_config(["mpc"], 1, 1, 0, 10, "authors").digest()
    assert LeagueConfig.from_dict(authors.to_dict()) == authors


def test_a_league_plays_the_same_players_on_the_authors_dynamics(tmp_path):
    results = {}
    for dynamics in ("inverted", "authors"):
        config = league_config(["mprl", "ql", "mpc"], 1, 1, 0, 200, "authors", dynamics)
        with ResultStore(tmp_path / f"{dynamics}.db") as store:
            results[dynamics] = run_league(config, store)
    authors, inverted = results["authors"], results["inverted"]
    assert authors.config.dynamics == "authors" and inverted.config.dynamics == "inverted"
    assert authors.player("ql").episodes != inverted.player("ql").episodes  # another plant
    assert authors.player("mpc").violations > 0 == inverted.player("mpc").violations
    # the players are not told: the MPC plans with the inverted dynamics' model on either plant
    planned = registry.create("mpc(actuator=authors)", world="pendulum").task.qp.a
    assert np.array_equal(planned, linearise(CartPendulum(actuator="authors"))[0])
    assert not np.allclose(planned, linearise(CartPendulum(actuator="authors", dynamics="authors"))[0])


def test_arena_pendulum_plays_the_authors_dynamics(tmp_path):
    out = tmp_path / "league.json"
    args = ["pendulum", "--dynamics", "authors", "--actuator", "authors", "--agents", "mprl,ql"]
    result = runner.invoke(app, [*args, "--episodes", "1", "--seeds", "1", "--json", str(out)])
    assert result.exit_code == 0, result.output
    assert "dynamics authors" in result.output
    league = json.loads(out.read_text())["league"]
    assert (league["dynamics"], league["actuator"], league["max_steps"]) == ("authors", "authors", 450)


def test_the_paper_rule_throws_the_authors_hanging_pole_out_where_it_catches_the_inverted_one():
    """The same rule on the two plants, from 134° at rest: −125 N brings the inverted pole back into the band
    in one step, and drives the authors' hanging pole further from π until it falls (past 90°)."""
    for dynamics, ends_in_a_fall in (("inverted", False), ("authors", True)):
        env, task = CartPendulum(actuator="authors", dynamics=dynamics), PendulumHandover(actuator="authors")
        state, steps = (0.0, 0.0, 134.0 * RAD, 0.0), 0
        while (action := task.model_action(np.array([state[2] / RAD, state[3] / RAD, 0, 0], np.float32))) is not None:
            assert action == 0  # −125 N, the paper's "left" at ≤ 135°
            state, steps = env.advance(state, env.levels[action]), steps + 1
            if state[2] < math.pi / 2:
                break
        assert (state[2] < math.pi / 2) == ends_in_a_fall and steps <= 10
