"""The round-robin schedule: every pair, both sides, N games, deterministic seeds; the player list checks."""

from __future__ import annotations

from collections import Counter
from dataclasses import replace
from itertools import combinations

import pytest

from agents.registry import UnknownAgentError
from agents.spec import SpecError
from arena.core.seeds import derive_seed
from tournaments.competitions.schedule import PlayerListError, canonical_players, schedule
from tournaments.play.rules import GameRules
from tournaments.results.configs import TournamentConfig

PLAYERS = ("random", "tracker", "tracker(deadzone=4.0)", "cpu")
CONFIG = TournamentConfig(PLAYERS, games=3, seed=11, rules=GameRules(2, 500, timing="simultaneous"), learn=False)


def test_every_pair_meets_on_both_sides_with_n_games_and_cpu_always_left():
    tasks = schedule(CONFIG)
    keys = [task.key for task in tasks]
    assert len(keys) == len(set(keys))
    games_per_pair = Counter()
    for task in tasks:
        assert task.right != "cpu"
        games_per_pair[frozenset(task.key)] += task.games
        expected = 2 * CONFIG.games if task.left == "cpu" else CONFIG.games
        assert task.games == expected
    assert set(games_per_pair) == {frozenset(pair) for pair in combinations(PLAYERS, 2)}
    assert set(games_per_pair.values()) == {2 * CONFIG.games}
    two_player = [p for p in PLAYERS if p != "cpu"]
    for first, second in combinations(two_player, 2):
        assert (first, second) in keys and (second, first) in keys
    assert len(tasks) == 2 * 3 + 3  # three two-player pairs on both sides, three pairs with cpu


def test_match_seeds_derive_from_tournament_seed_and_pairing_only():
    tasks = schedule(CONFIG)
    for task in tasks:
        assert task.seed == derive_seed(CONFIG.seed, task.right, task.left)
        assert (task.rules, task.learn) == (GameRules(2, 500, timing="simultaneous"), False)
    assert len({task.seed for task in tasks}) == len(tasks)
    assert schedule(CONFIG) == tasks
    reordered = {task.key: task.seed for task in schedule(replace(CONFIG, players=PLAYERS[::-1]))}
    assert reordered == {task.key: task.seed for task in tasks}
    other_seed = {task.key: task.seed for task in schedule(replace(CONFIG, seed=12))}
    assert all(other_seed[task.key] != task.seed for task in tasks)


def test_config_digest_is_stable_and_sees_every_field():
    assert CONFIG.digest() == TournamentConfig.from_dict(CONFIG.to_dict()).digest()
    assert CONFIG.digest() == replace(CONFIG, players=PLAYERS[::-1]).digest()
    changed = [
        replace(CONFIG, players=PLAYERS[:3]),
        replace(CONFIG, games=4),
        replace(CONFIG, seed=0),
        replace(CONFIG, rules=replace(CONFIG.rules, points_to_win=3)),
        replace(CONFIG, rules=replace(CONFIG.rules, max_steps=501)),
        replace(CONFIG, rules=replace(CONFIG.rules, openings="noop:30")),
        replace(CONFIG, rules=replace(CONFIG.rules, sticky=0.25)),
        replace(CONFIG, rules=replace(CONFIG.rules, timing="fair")),
        replace(CONFIG, learn=True),
    ]
    assert len({CONFIG.digest(), *(config.digest() for config in changed)}) == 1 + len(changed)


def test_players_are_canonical_and_checked():
    assert canonical_players(["tracker( deadzone = 4.0 )", "cpu"]) == ("tracker(deadzone=4)", "cpu")
    with pytest.raises(PlayerListError, match="at least two"):
        canonical_players(["tracker"])
    with pytest.raises(PlayerListError, match="more than once"):
        canonical_players(["tracker", "random", "tracker()"])
    with pytest.raises(UnknownAgentError, match="trackr"):
        canonical_players(["trackr", "cpu"])
    with pytest.raises(SpecError, match="no parameter"):
        canonical_players(["tracker(speed=1)", "cpu"])


def test_a_gauntlet_plays_its_player_against_each_other_one_only():
    config = TournamentConfig(("mprl", "mpc", "ql", "cpu"), 2, 0, GameRules(21, 100), False, gauntlet="mprl")
    keys = [task.key for task in schedule(config)]
    assert keys == [("mprl", "mpc"), ("mpc", "mprl"), ("mprl", "ql"), ("ql", "mprl"), ("mprl", "cpu")]
    round_robin = {task.key: task for task in schedule(replace(config, gauntlet=None))}
    assert all(round_robin[task.key] == task for task in schedule(config))  # the same matches, same seeds
