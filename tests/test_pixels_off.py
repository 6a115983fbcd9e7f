"""Pong envs without pixels: what the game loop makes when no player reads them (issue 14).

Players declare whether they read an observation's pixels (``Agent.reads_pixels``, true unless a player
says otherwise); an env made for players that do not never grabs the RGB frame, and its observations hold
the features alone. Those observations pass the envs' own checkers, refuse a pixel read with one clear
error, and everything else an env offers stays exact: ``state()``, ``render()``, copies, and games that end
as they did (the frame loop asks for the game's end only on a scoring frame). The features themselves are
compared with the RGB path in tests/test_observation_equivalence.py.
"""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

from agents import registry
from agents.base import Agent
from agents.entrants import resolve
from agents.scripted.tracker import TrackerPlayer
from arena.core.errors import UserError
from arena.core.sides import SIDES
from arena.worlds.pong.actions import DOWN, STAY, UP
from arena.worlds.pong.observation import FeaturesOnly, PixelsOffError, observation_space
from arena.worlds.pong.two_player import TIMINGS, PongArena
from arena.worlds.pong.vs_cpu import PongVsCPU
from tournaments.play.envs import make_pong_env, reads_pixels
from tournaments.play.match import play_match
from tournaments.play.players import PlayerError
from tournaments.play.rules import DEFAULT_RULES, GameRules


def test_a_features_only_observation_refuses_its_pixels_with_one_clear_error():
    features = np.array([1, 2, 0.5, -0.5, 1, 30, 40], np.float32)
    observation = FeaturesOnly(features=features)
    for read in (lambda o: o["pixels"], lambda o: o.get("pixels"), lambda o: o.get("pixels", 0)):
        with pytest.raises(PixelsOffError, match=r"pixels=False.*pixels=True") as refused:
            read(observation)
        assert isinstance(refused.value, UserError) and isinstance(refused.value, KeyError)
        assert str(refused.value).startswith("this Pong env was made with pixels=False")  # not KeyError's quotes
    with pytest.raises(KeyError, match="other"):
        observation["other"]
    assert observation.get("other") is None and "pixels" not in observation and list(observation) == ["features"]
    assert observation["features"] is features and observation.get("features") is features
    for twin in (copy.deepcopy(observation), pickle.loads(pickle.dumps(observation))):
        assert type(twin) is FeaturesOnly and np.array_equal(twin["features"], features)
    assert observation_space("dict", pixels=False).contains(observation)
    assert not observation_space("dict").contains(observation)


def test_every_built_in_player_but_dqn_on_pixels_reads_only_the_features():
    """A plugin (any Agent that does not say) gets pixels: a wrong default could only cost time."""

    class Plugin(Agent):
        name = "plugin"

        def act(self, observation: dict) -> int:
            return 0

    assert Plugin().reads_pixels
    for spec in ("tracker", "random", "cpu", "mpc", "ql@fresh", "mprl@fresh", "dqn@fresh"):
        assert not registry.create(spec).reads_pixels, spec
    assert registry.create("dqn(mode=pixels)@fresh").reads_pixels
    assert not reads_pixels([TrackerPlayer(), TrackerPlayer()]) and reads_pixels([TrackerPlayer(), Plugin()])


class PixelReader(TrackerPlayer):
    """The tracker, reading its pixels every step (as a pixel player does) and saying so, or not."""

    def __init__(self, declares: bool) -> None:
        super().__init__()
        self.reads_pixels = declares
        self.frames = 0

    def act(self, observation: dict) -> int:
        assert observation["pixels"].shape == (210, 160, 3)
        self.frames += 1
        return super().act(observation)


@pytest.mark.slow
@pytest.mark.parametrize("left", ["tracker", "cpu"])
def test_the_game_loop_gives_pixels_to_a_player_that_reads_them_and_refuses_one_that_did_not_say(left):
    reader = PixelReader(declares=True)
    agents = {"right": reader} | ({} if left == "cpu" else {"left": TrackerPlayer()})
    (game,) = play_match(resolve("tracker"), resolve(left), 1, seed=0, rules=GameRules(1, 300), agents=agents).games
    assert reader.frames == game.steps > 50  # every observation it acted on (two trackers rally past the cap)
    with pytest.raises(PlayerError, match="right player tracker raised PixelsOffError") as refused:
        play_match(
            resolve("tracker"),
            resolve(left),
            1,
            seed=0,
            rules=GameRules(1),
            agents=agents | {"right": PixelReader(False)},
        )
    assert isinstance(refused.value.__cause__, PixelsOffError)
    env = make_pong_env(DEFAULT_RULES, left == "cpu", pixels=reads_pixels(agents.values()))
    assert getattr(env, "env", env).pixels
    env.close()


def test_the_envs_without_pixels_pass_their_api_checkers():
    arena = PongArena(obs_type="dict", max_cycles=300, pixels=False)
    parallel_api_test(arena, num_cycles=300)
    arena.close()
    cpu = PongVsCPU(obs_type="dict", pixels=False)
    check_env(cpu, skip_render_check=True)
    cpu.close()


@pytest.mark.parametrize("timing", TIMINGS)
@pytest.mark.parametrize("render", [False, True])
def test_state_render_and_copies_of_an_arena_without_pixels_are_exact(render, timing):
    """Against an arena with pixels playing the same moves, whose right player's pixels are the true frame
    (under the fair timing the emulator has drawn the left player's peek since)."""
    env = PongArena(obs_type="dict", pixels=False, render_mode="rgb_array" if render else None, timing=timing)
    seen = PongArena(obs_type="dict", timing=timing)
    env.reset(seed=2)
    seen.reset(seed=2)
    for step in range(120):
        actions = {"right": UP if step % 9 < 5 else DOWN, "left": DOWN}
        observations, *_ = env.step(actions)
        true_frame = seen.step(actions)[0]["right"]["pixels"]
        assert type(observations["left"]) is FeaturesOnly
        if step % 20 == 0:
            assert np.array_equal(env.state(), true_frame)
            if render:
                assert np.array_equal(env.render(), true_frame)
            else:
                assert env.render() is None
    frame = true_frame
    twin = copy.deepcopy(env)  # a new emulator, which has not drawn this step's screen
    assert np.array_equal(twin.state(), frame) and np.array_equal(env.state(), frame)
    for _ in range(60):
        ours, theirs = env.step({"right": UP, "left": DOWN}), twin.step({"right": UP, "left": DOWN})
        assert all(np.array_equal(ours[0][side]["features"], theirs[0][side]["features"]) for side in SIDES)
        assert ours[1:] == theirs[1:]
        assert np.array_equal(twin.state(), env.state())
    saved = env.clone_state()
    env.step({"right": DOWN, "left": UP})
    frame = env.state()
    env.restore_state(saved)  # the emulator goes back; state() stays the last step's until the next step
    assert np.array_equal(env.state(), frame)
    env.close()
    twin.close()
    seen.close()


def test_a_game_can_only_end_on_a_frame_that_scores():
    """What lets the arena's frame loop ask the emulator for the game's end only after a point: a whole game
    to 21, one frame a step, asking after every frame."""
    env = PongArena(obs_type="dict", frame_skip=1, pixels=False)
    tracker, frames, points = TrackerPlayer(), 0, 0
    observations, _ = env.reset(seed=0)
    while not env.ale.game_over():
        observations, rewards, terminations, *_ = env.step({"right": tracker.act(observations["right"]), "left": STAY})
        frames += 1
        points += rewards["right"] != 0
        if env.ale.game_over():
            assert rewards["right"] != 0, frames  # the end came with a point
        assert terminations["right"] == env.ale.game_over(), frames
    assert points >= 21 and max(env.scoreboard.points.values()) == 21 and frames > 1000
    env.close()
