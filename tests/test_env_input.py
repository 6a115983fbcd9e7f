"""The envs refuse bad input with a clear error, as Gymnasium's own envs do (:mod:`arena.worlds.env_input`),
on the real emulator: an action outside the space, of the wrong type or missing is a ``ValueError``, so is a
bad reset option or constructor value, and a step after the game ended or after ``close()`` is a
``RuntimeError``; nothing is played as some other value."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium
import numpy as np
import pytest

import arena  # noqa: F401  (registers arena/PongVsCPU-v0)
from arena import pong_v0
from arena.worlds.pendulum.env import CartPendulum
from arena.worlds.pong.two_player import TIMINGS, PongArena
from arena.worlds.pong.vs_cpu import PongVsCPU
from tournaments.play.envs import SinglePlayer

BAD_ACTIONS = [-1, 3, 1.0, np.float32(1), True, None, "1", np.array([1]), np.bool_(True)]
GOOD_ACTIONS = [0, 2, np.int64(1), np.uint8(2), np.array(1)]


def arena_step(timing: str) -> Callable[[Any], Any]:
    """A step of a two-player arena whose right player gives ``action``, the left one staying."""
    env = PongArena(obs_type="features", timing=timing)
    env.reset(seed=0)
    return lambda action: env.step({"right": action, "left": 0})


def left_step(timing: str) -> Callable[[Any], Any]:
    env = PongArena(obs_type="features", timing=timing)
    env.reset(seed=0)
    return lambda action: env.step({"right": 0, "left": action})


def turns_step(timing: str) -> Callable[[Any], Any]:
    """The left player's action in the turn API (the right one stays)."""
    env = PongArena(obs_type="features", timing=timing)
    env.start(seed=0)

    def step(action: Any) -> Any:
        env.first_turn(0)
        return env.second_turn(action)

    return step


def aec_step(timing: str) -> Callable[[Any], Any]:
    env = pong_v0.env(obs_type="features", timing=timing)
    env.reset(seed=0)
    return env.step


def cpu_step(_timing: str) -> Callable[[Any], Any]:
    env = gymnasium.make("arena/PongVsCPU-v0", obs_type="features")
    env.reset(seed=0)
    return env.step


def pendulum_step(_timing: str) -> Callable[[Any], Any]:
    env = CartPendulum()
    env.reset(seed=0)
    return env.step


STEPS = {"arena": arena_step, "arena left": left_step, "turns": turns_step, "aec": aec_step, "cpu": cpu_step,
         "pendulum": pendulum_step}  # fmt: skip
TWO = ("arena", "arena left", "turns", "aec")  # the two-player envs, under each timing


@pytest.mark.parametrize(
    ("kind", "timing"), [(kind, timing) for kind in STEPS for timing in TIMINGS if timing == "fair" or kind in TWO]
)
def test_an_action_outside_the_space_or_of_another_type_is_a_value_error(kind: str, timing: str) -> None:
    """-1 would read the last of a tuple of actions (down), 1.0 would index as up: both are refused, and so
    are bools, None, strings and arrays of one element; every integer of the space is played."""
    step = STEPS[kind](timing)
    for action in GOOD_ACTIONS:
        step(action)
    bad = [action for action in BAD_ACTIONS if not (kind == "pendulum" and action == 3)]  # its space is Discrete(5)
    for action in bad:
        with pytest.raises(ValueError, match=r"an action is an integer in \[0, [35]\)"):
            step(action)
    step(0)  # a refused action leaves the env playing


def test_a_step_needs_every_players_action_and_no_other() -> None:
    env = PongArena(obs_type="features")
    env.reset(seed=0)
    for actions in ({"right": 1}, {"left": 1}, {}, {"right": 0, "left": 0, "referee": 0}, [0, 0], None):
        with pytest.raises(ValueError, match="a step takes both players' actions"):
            env.step(actions)  # type: ignore[arg-type]
    assert env.scoreboard.steps == 0  # nothing was played
    single = SinglePlayer(PongVsCPU(obs_type="features"))
    single.reset(seed=0)
    for actions in ({}, {"left": 0}, {"right": 0, "left": 0}):
        with pytest.raises(ValueError, match="a step takes the one player's action"):
            single.step(actions)


def played_out(env: Any, step: Callable[[], tuple]) -> None:
    """Steps ``env`` until its game ends."""
    for _ in range(10_000):
        _, _, terminated, truncated, _ = step()
        if isinstance(terminated, dict):
            terminated, truncated = any(terminated.values()), any(truncated.values())
        if terminated or truncated:
            return
    raise AssertionError("the game did not end")


@pytest.mark.parametrize("timing", TIMINGS)
def test_a_step_after_the_game_ended_or_after_close_is_an_error(timing: str) -> None:
    """A game of one point ends, and the next step is refused instead of playing (and paying) on: the
    parallel step, the turns and the AEC env; a reset starts the next game; after ``close()`` neither works."""
    env = PongArena(obs_type="features", points_to_win=1, timing=timing)
    env.reset(seed=0)
    played_out(env, lambda: env.step({"right": 0, "left": 0}))
    points = dict(env.scoreboard.points)
    assert max(points.values()) == 1
    for play in (lambda: env.step({"right": 0, "left": 0}), lambda: env.first_turn(0), lambda: env.second_turn(0)):
        with pytest.raises(RuntimeError, match="the game is over: reset"):
            play()
    assert env.scoreboard.points == points
    env.reset(seed=1)
    env.step({"right": 0, "left": 0})
    env.close()
    for play in (lambda: env.step({"right": 0, "left": 0}), lambda: env.reset(seed=0)):
        with pytest.raises(RuntimeError, match="the env is closed"):
            play()

    aec = pong_v0.raw_env(obs_type="features", points_to_win=1, timing=timing)
    aec.reset(seed=0)
    while not (aec.terminations["right"] or aec.truncations["right"]):
        aec.step(0)
    while aec.agents:
        aec.step(None)  # PettingZoo's dead steps
    with pytest.raises(RuntimeError, match="the game is over: reset"):
        aec.step(0)


def test_a_step_of_a_one_player_env_after_its_end_before_its_reset_or_after_close_is_an_error() -> None:
    cpu = PongVsCPU(obs_type="features", max_steps=3)
    with pytest.raises(RuntimeError, match="reset first"):
        cpu.step(0)
    cpu.reset(seed=0)
    played_out(cpu, lambda: cpu.step(0))
    with pytest.raises(RuntimeError, match="the game is over or not begun: reset first"):
        cpu.step(0)
    cpu.reset(seed=0)
    cpu.close()
    with pytest.raises(RuntimeError, match="the env is closed"):
        cpu.step(0)
    pendulum = CartPendulum(max_steps=3)
    with pytest.raises(RuntimeError, match="reset first"):
        pendulum.step(0)
    pendulum.reset(seed=0)
    played_out(pendulum, lambda: pendulum.step(2))
    with pytest.raises(RuntimeError, match="the episode is over or not begun: reset first"):
        pendulum.step(2)


@pytest.mark.parametrize(
    "make", [lambda: PongArena(obs_type="features"), lambda: PongVsCPU(obs_type="features")], ids=["arena", "cpu"]
)
def test_reset_options_are_checked_and_an_openings_length_bounded(make: Callable[[], Any]) -> None:
    """A billion no-op steps would allocate 4 billion frames (a MemoryError); a string of options would raise
    an AttributeError; a mistyped opening would play the power-on position."""
    env = make()
    refused = [
        ({"opening": {"noop_steps": 10**9}}, "noop_steps must be a whole number from 0 to 4000, got 1000000000"),
        ({"opening": {"noop_frames": -1}}, "noop_frames must be a whole number from 0 to 4000"),
        ({"opening": {"noop_steps": 2.5}}, "noop_steps must be a whole number"),
        ({"opening": {"moves": [[0, 3]]}}, r"a move is \[right, left\], each 0, 1 or 2"),
        ({"opening": {"moves": [[1, 1]] * 1001}}, "moves must be a list of at most 1000"),
        ({"opening": {"castle": 1}}, "an opening is one of noop_steps, noop_frames or moves"),
        ({"opening": "noop"}, "an opening is one of noop_steps, noop_frames or moves"),
        ("opening", "reset options are a dict or None, got str"),
        ([("opening", None)], "reset options are a dict or None, got list"),
    ]
    for options, message in refused:
        with pytest.raises(ValueError, match=message):
            env.reset(seed=0, options=options)
    env.reset(seed=0, options={"opening": {"noop_frames": 3}})
    env.reset(seed=0, options={"opening": None, "options": 1})  # keys it does not know are left alone
    with pytest.raises(ValueError, match="reset options are a dict or None"):
        CartPendulum().reset(seed=0, options="x")  # type: ignore[arg-type]


MAKERS: dict[str, Callable[..., Any]] = {
    "arena": PongArena,
    "cpu": PongVsCPU,
    "gymnasium.make": lambda **kwargs: gymnasium.make("arena/PongVsCPU-v0", **kwargs),
}


@pytest.mark.filterwarnings("ignore:.*render_mode=.bogus.:UserWarning")
@pytest.mark.parametrize("kind", MAKERS)
def test_constructor_values_are_checked_as_gymnasiums_envs_check_them(kind: str) -> None:
    make = MAKERS[kind]
    refused = [
        ({"render_mode": "bogus"}, "render_mode must be one of 'rgb_array' or None, got 'bogus'"),
        ({"render_mode": "human"}, "render_mode must be one of 'rgb_array' or None"),
        ({"repeat_action_probability": 2.0}, r"repeat_action_probability must be a probability in \[0, 1\], got 2.0"),
        ({"repeat_action_probability": -0.1}, "repeat_action_probability must be a probability"),
        ({"repeat_action_probability": float("nan")}, "repeat_action_probability must be a probability"),
        ({"repeat_action_probability": "0.25"}, "repeat_action_probability must be a probability"),
        ({"frame_skip": 0}, "frame_skip must be a whole number of at least 1, got 0"),
        ({"frame_skip": 2.5}, "frame_skip must be a whole number of at least 1"),
    ]
    if kind == "gymnasium.make":  # its "human" is the env's "rgb_array" behind Gymnasium's HumanRendering
        refused = [(kwargs, message) for kwargs, message in refused if kwargs.get("render_mode") != "human"]
    for kwargs, message in refused:
        with pytest.raises(ValueError, match=message):
            make(**kwargs)
    make(render_mode="rgb_array", repeat_action_probability=1, frame_skip=1).close()


def test_the_pendulums_values_are_checked() -> None:
    for kwargs, message in [
        ({"render_mode": "bogus"}, "render_mode must be one of 'rgb_array' or None"),
        ({"max_speed": float("nan")}, "max_speed must be a finite number, got nan"),
        ({"speed_gain": float("inf")}, "speed_gain must be a finite number"),
        ({"n_speeds": 2.0}, "n_speeds must be a whole number of at least 2"),
        ({"max_steps": 0}, "max_steps must be a whole number of at least 1"),
    ]:
        with pytest.raises(ValueError, match=message):
            CartPendulum(**kwargs)


@pytest.mark.parametrize(
    "make",
    [lambda: PongArena(obs_type="features", points_to_win=1), lambda: PongVsCPU(obs_type="features", points_to_win=1)],
    ids=["arena", "cpu"],
)
def test_a_restored_state_plays_on_from_before_the_games_end(make: Callable[[], Any]) -> None:
    """A state saved before the game's one point, restored after the game ended, plays that point again
    with the same steps and reward: the score and the game in progress come back with the emulator."""
    env = make()
    env.reset(seed=0)
    two = isinstance(env, PongArena)
    step = (lambda: env.step({"right": 0, "left": 0})) if two else (lambda: env.step(0))
    for _ in range(5):
        step()
    saved = env.clone_state()
    rewards = []
    for _ in range(10_000):
        _, reward, terminated, _, info = step()
        rewards.append(reward)
        if terminated["right"] if two else terminated:
            break
    steps = int((info["right"] if two else info)["steps"])  # type: ignore[index]
    env.restore_state(saved)
    assert env.scoreboard.steps == 5
    replayed = [step()[1] for _ in rewards]
    assert replayed == rewards and env.scoreboard.steps == steps
