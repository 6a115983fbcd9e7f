"""The two-player arena's timings: under the fair one the players decide in turn, the left one on the court a
frame after the right one decided; the AEC env, the game loop, the batch loop and the parallel step play that
one game, PettingZoo's tests pass on it, equal players score level from either seat, and the simultaneous
timing plays the games it always played."""

from __future__ import annotations

import functools
import warnings
from dataclasses import replace

import numpy as np
import pytest
import torch
from pettingzoo.test import api_test, parallel_api_test, parallel_seed_test, seed_test

from agents import registry
from agents.entrants import resolve
from arena.cli.app import app
from arena.core.seeds import derive_seed
from arena.worlds.pong.perception import PongPerception
from arena.worlds.pong.turns import PongArenaAEC
from arena.worlds.pong.two_player import TIMINGS, PongArena
from tests.helpers import runner
from tournaments.play.env_batch import LocalEnvs
from tournaments.play.envs import make_pong_env
from tournaments.play.game import GameStart, agent_seeds, game_loop, play_game
from tournaments.play.match import play_match
from tournaments.play.openings import TOURNAMENT, OpeningBook
from tournaments.play.players import OnePerGame
from tournaments.play.rules import GameRules
from tournaments.results.configs import TournamentConfig
from tournaments.results.store import ResultStore

pytestmark = [pytest.mark.slow, pytest.mark.usefixtures("one_torch_thread")]
# ε = 0 and no update (learning_starts past what the buffer can hold): a DQN that records every transition it
# is shown and always acts the same
RECORDER = "dqn(eps_start=0,eps_end=0,learning_starts=100000000,batch_size=32,buffer_size=20000)"


class ParallelOnly:
    """An arena seen through its parallel API (and its game's fingerprint) alone: the game loop then steps it
    with both moves at once."""

    def __init__(self, env: PongArena) -> None:
        self.env = env

    @property
    def fingerprint(self) -> str:
        return self.env.fingerprint

    def reset(self, seed=None, options=None):
        return self.env.reset(seed=seed, options=options)

    def step(self, actions):
        return self.env.step(actions)


def _aec_game(seed: int, options: dict | None, timing: str) -> tuple[float, int, str]:
    """``mpc`` against ``random`` to 3 points in the AEC env: the right player's reward, the steps, the
    fingerprint."""
    env = PongArenaAEC(obs_type="dict", pixels=False, points_to_win=3, max_cycles=3000, timing=timing)
    agents = {"right": registry.create("mpc"), "left": registry.create("random")}
    env.reset(seed=seed, options=options)
    for side, agent_seed in agent_seeds(seed, agents).items():
        agents[side].reset(agent_seed)
    total = 0.0
    for agent in env.agent_iter():
        observation, reward, terminated, truncated, info = env.last()
        total += reward if agent == "right" else 0.0
        env.step(None if terminated or truncated else agents[agent].act(observation))
    fingerprint = env.fingerprint
    env.close()
    return total, int(info["steps"]), fingerprint


@pytest.mark.parametrize("timing", TIMINGS)
def test_the_aec_env_passes_pettingzoos_api_and_seed_tests(timing):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # PettingZoo's notes on agent names and observation dtypes
        api_test(PongArenaAEC(obs_type="dict", max_cycles=300, timing=timing), num_cycles=300)
        seed_test(
            functools.partial(PongArenaAEC, obs_type="dict", max_cycles=200, pixels=False, timing=timing),
            num_cycles=200,
        )
        parallel_seed_test(
            functools.partial(PongArena, obs_type="dict", max_cycles=200, pixels=False, timing=timing), num_cycles=200
        )
        parallel_api_test(PongArena(obs_type="dict", max_cycles=300, pixels=False, timing=timing), num_cycles=300)


@pytest.mark.parametrize("timing", TIMINGS)
def test_the_game_loop_the_aec_env_and_the_parallel_step_play_one_game(timing):
    """The same seeds and openings: the same points, steps and fingerprints (every point's step and RAM)."""
    book = OpeningBook.parse(TOURNAMENT)
    for seed in range(3):
        opening = book.opening(seed, 0)
        options = None if opening is None else {"opening": opening}
        games = []
        for view in (lambda env: env, ParallelOnly):
            env = make_pong_env(GameRules(3, 3000, timing=timing), against_cpu=False, pixels=False)
            agents = {"right": registry.create("mpc"), "left": registry.create("random")}
            played = play_game(view(env), agents, seed, options=options)
            games.append((played.rewards["right"], played.steps, played.infos["right"]["fingerprint"]))
        games.append(_aec_game(seed, options, timing))
        assert games[0][1] > 100 and games[0][0] != 0
        assert games[0] == games[1] == games[2], (seed, games)


def test_the_left_player_sees_the_court_a_frame_after_the_right_player_decides():
    """In turns: after the right player's move one frame runs, and the left player's features are the paper's
    perception of that frame (its own, seeded apart); the right player's are of the frame that ends the step.
    Its pixels are that frame mirrored (the env's observation module), its serve the court's."""
    env = PongArena(obs_type="dict", points_to_win=21, max_cycles=5000)
    seed = 3
    observations, _ = env.start(seed=seed)
    right, left = PongPerception(seed), PongPerception(derive_seed(seed, "left", "perception"))
    right.update(env.ale.getScreenRGB())
    players = {"right": registry.create("tracker"), "left": registry.create("mpc")}
    for player in players.values():
        player.reset(0)
    frames_before = env.ale.getFrameNumber()
    for step in range(1500):
        assert np.array_equal(observations["right"]["features"], right.features_array("right")), step
        left_view = env.first_turn(players["right"].act(observations["right"]))
        assert env.ale.getFrameNumber() == frames_before + 4 * step + 1
        left.update(env.ale.getScreenRGB())
        assert np.array_equal(left_view["features"], left.features_array("left")), step
        assert np.array_equal(env.state(), env.ale.getScreenRGB())  # mid-step, the emulator's frame
        observations, _, terminations, truncations, _ = env.second_turn(players["left"].act(left_view))
        right.update(env.ale.getScreenRGB())
        if terminations["right"] or truncations["right"]:
            break
    assert step > 1000 and right.full_scans > 10
    env.close()


def _right_seat_rewards(timing: str) -> list[int]:
    match = play_match(resolve("tracker"), resolve("tracker"), 4, 17, GameRules(3, 3000, TOURNAMENT, timing=timing))
    return [game.game_reward("right") for game in match.games]


def test_equal_players_score_level_from_either_seat_under_the_fair_timing():
    """The deterministic tracker against itself, from four seeded openings: the right seat's mean game reward
    within ±1 under the fair timing (the seat-bias target), at least +2 under the simultaneous one
    (benchmarks/seat_bias.py measures more games)."""
    fair, simultaneous = _right_seat_rewards("fair"), _right_seat_rewards("simultaneous")
    assert abs(sum(fair)) <= len(fair), fair
    assert sum(simultaneous) >= 2 * len(simultaneous), simultaneous


def test_the_second_player_learns_in_turns_what_it_saw_next_in_both_loops():
    """A recording DQN on the left (the second to decide) learns from each step once the next step's first
    turn shows it the court: each transition's next observation is the next one's observation (the game goes
    on after a point), the last one ends the game, and the batch loop gives it exactly the transitions of the
    one game loop."""
    seed = 11

    def recorder():
        agent = registry.create(RECORDER)
        agent.training = True
        return agent

    one = recorder()
    env = make_pong_env(GameRules(2, 3000), against_cpu=False, pixels=False)
    played = play_game(env, {"right": registry.create("mpc"), "left": one}, seed)
    batched = recorder()
    envs = LocalEnvs([make_pong_env(GameRules(2, 3000), against_cpu=False, pixels=False)])
    players = {"right": OnePerGame([registry.create("mpc")]), "left": OnePerGame([batched])}
    start = GameStart(seed, None, agent_seeds(seed, players))
    game_loop(envs, players, lambda _, begun, __: None if begun else start, lambda ended: None)
    buffers = {"one": one.core.buffer, "batched": batched.core.buffer}
    rows = {name: buffer[: buffer.write_count] for name, buffer in buffers.items()}
    data = rows["one"]
    assert len(data) == played.steps > 50
    assert torch.equal(data["next", "observation"][:-1], data["observation"][1:])
    assert bool(data["next", "done"][-1])
    for key in ("observation", "action", ("next", "observation"), ("next", "reward"), ("next", "done")):
        assert torch.equal(rows["one"][key], rows["batched"][key]), key


@pytest.mark.parametrize("timing", TIMINGS)
def test_a_stored_game_replays_with_the_timing_it_was_played_with(tmp_path, timing):
    db = tmp_path / "r.db"
    played = runner.invoke(
        app, ["tournament", "--agents", "mpc,random", "--games", "1", "--points", "2", "--timing", timing, "--db", db]
    )
    assert played.exit_code == 0, played.output
    with ResultStore(db, readonly=True) as store:
        assert store.tournament().config.rules.timing == timing
    for label in ("1/1", "2/1"):
        again = runner.invoke(app, ["replay", str(db), label])
        assert again.exit_code == 0 and "the same game" in again.stdout, again.output


def test_a_config_names_its_timing_and_another_timing_is_another_run():
    config = TournamentConfig(("mpc", "tracker"), 1, 0, GameRules(5, 8000, "noop:30", timing="simultaneous"), False)
    assert config.to_dict()["rules"]["timing"] == "simultaneous"
    assert TournamentConfig.from_dict(config.to_dict()) == config
    assert replace(config, rules=replace(config.rules, timing="fair")).digest() != config.digest()
