"""The one game loop: seeded matches are reproducible and report both players' points, and a game shows its
frames."""

from __future__ import annotations

import numpy as np
import pytest

from agents import registry
from agents.entrants import resolve
from arena.core.seeds import derive_seed
from tournaments.play.envs import make_pong_env
from tournaments.play.game import play_game
from tournaments.play.match import play_match
from tournaments.play.rules import GameRules


@pytest.mark.slow
def test_same_seed_gives_identical_results_and_another_seed_differs():
    first = play_match(resolve("tracker"), resolve("random"), games=2, seed=7, rules=GameRules(3))
    again = play_match(resolve("tracker"), resolve("random"), games=2, seed=7, rules=GameRules(3))
    other = play_match(resolve("tracker"), resolve("random"), games=2, seed=8, rules=GameRules(3))
    strip = lambda match: [(g.points, g.steps, g.truncated) for g in match.games]  # noqa: E731
    assert strip(first) == strip(again)
    assert strip(first) != strip(other)


@pytest.mark.slow
def test_matches_against_the_cpu_use_the_single_player_env():
    match = play_match(resolve("tracker"), resolve("cpu"), games=1, seed=0, rules=GameRules(2))
    game = match.games[0]
    assert max(game.points.values()) == 2
    assert game.game_reward("right") == -game.game_reward("left") == game.points["right"] - game.points["left"]
    assert set(match.to_dict()["games"][0]["game_reward"]) == {"right", "left"}


def test_derived_seeds_are_stable_and_distinct():
    assert derive_seed(1, "a", "b") == derive_seed(1, "a", "b")
    assert len({derive_seed(1, i) for i in range(1000)}) == 1000


def test_a_game_shows_its_first_frame_and_the_frame_after_each_step():
    """``on_frame`` gets the frame after the reset and one after each step, the last the court the game
    ended on."""
    env = make_pong_env(GameRules(1), against_cpu=False, render=True, pixels=False)
    frames: list[np.ndarray] = []
    played = play_game(env, {"right": registry.create("tracker"), "left": registry.create("random")}, 3, frames.append)
    assert len(frames) == played.steps + 1 > 20
    assert np.array_equal(frames[-1], env.render()) and not np.array_equal(frames[0], frames[-1])
    env.close()
