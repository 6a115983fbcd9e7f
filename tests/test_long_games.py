"""Long games: a rally still going at step 16 303 of a two-player game ends with every later point to the left
player (docs/seats.md, "Long games"), and the default step cap ends every game before that step."""

from __future__ import annotations

import pytest

from agents.entrants import resolve
from arena.worlds.pong.scoreboard import DEFAULT_MAX_STEPS
from tournaments.play.match import play_match
from tournaments.play.openings import TOURNAMENT
from tournaments.play.rules import GameRules

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses

ROM_STEP = 16_303  # the step of a rally after which the left player scores every point


def test_a_rally_at_step_16303_hands_the_left_every_point_and_the_default_cap_ends_the_game_before() -> None:
    """Two trackers from the first opening of `arena play tracker vs tracker --seed 902` rally level from the
    serve: on a 20 000-step cap the left scores all 21 points after that step; on the default cap the game
    is cut before it, level at 0-0."""
    long_game = play_match(
        resolve("tracker"), resolve("tracker"), 1, 902, GameRules(max_steps=20_000, openings=TOURNAMENT)
    ).games[0]
    assert long_game.points == {"right": 0, "left": 21}
    assert ROM_STEP < long_game.steps < ROM_STEP + 1_000
    assert DEFAULT_MAX_STEPS < ROM_STEP
    default = play_match(resolve("tracker"), resolve("tracker"), 1, 902, GameRules(openings=TOURNAMENT)).games[0]
    assert default.points == {"right": 0, "left": 0}
    assert default.truncated and default.steps == DEFAULT_MAX_STEPS
