"""Bradley–Terry ratings on synthetic games with a known order, and the standings built from stored matches."""

from __future__ import annotations

import numpy as np
import pytest

from tournaments.play.match import GameResult
from tournaments.play.rules import GameRules
from tournaments.results.configs import TournamentConfig
from tournaments.results.ratings import ELO_PER_LOGIT, Outcome, bradley_terry
from tournaments.results.records import MatchRecord
from tournaments.results.standings import tally
from tournaments.results.store import StoredTournament

TRUE_ELO = {"strong": 400.0, "good": 150.0, "fair": 0.0, "weak": -550.0}


def synthetic_games(games: int, seed: int) -> list[Outcome]:
    """Games drawn from the Bradley–Terry model itself with the ratings above."""
    rng = np.random.default_rng(seed)
    players = list(TRUE_ELO)
    outcomes = []
    for _ in range(games):
        first, second = rng.choice(len(players), 2, replace=False)
        gap = (TRUE_ELO[players[first]] - TRUE_ELO[players[second]]) / ELO_PER_LOGIT
        outcomes.append(Outcome(players[first], players[second], float(rng.random() < 1 / (1 + np.exp(-gap)))))
    return outcomes


def test_ratings_recover_a_known_order_with_intervals_that_cover_it():
    ratings = bradley_terry(list(TRUE_ELO), synthetic_games(600, seed=1), seed=0)
    order = sorted(ratings, key=lambda player: -ratings[player].rating)
    assert order == list(TRUE_ELO)
    assert sum(r.rating for r in ratings.values()) == pytest.approx(0, abs=1e-6)
    centre = np.mean(list(TRUE_ELO.values()))
    for player, rating in ratings.items():
        assert rating.low < rating.rating < rating.high
        assert rating.low <= TRUE_ELO[player] - centre <= rating.high
        assert rating.high - rating.low < 300


def test_intervals_are_seeded_and_shrink_with_more_games():
    games = synthetic_games(400, seed=2)
    few, many = (bradley_terry(list(TRUE_ELO), sample, seed=3)["fair"] for sample in (games[:40], games))
    assert many.high - many.low < few.high - few.low
    mixed = [Outcome("a", "b", 1.0), Outcome("b", "a", 1.0), Outcome("a", "b", 0.5), Outcome("b", "a", 0.0)] * 3
    seeded = bradley_terry(["a", "b"], mixed, seed=3)
    assert seeded == bradley_terry(["a", "b"], mixed, seed=3) != bradley_terry(["a", "b"], mixed, seed=4)


def test_draws_are_half_a_win_and_a_clean_sweep_stays_finite():
    drawn = bradley_terry(["a", "b"], [Outcome("a", "b", 0.5)] * 10)
    assert drawn["a"].rating == pytest.approx(0, abs=1e-6) and drawn["b"].rating == pytest.approx(0, abs=1e-6)
    split = bradley_terry(["a", "b"], [Outcome("a", "b", 1.0), Outcome("b", "a", 1.0)] * 5)
    assert split["a"].rating == pytest.approx(drawn["a"].rating, abs=1e-6)
    sweep = bradley_terry(["a", "b"], [Outcome("a", "b", 1.0)] * 10)
    assert 200 < sweep["a"].rating < 2000 and sweep["b"].rating == pytest.approx(-sweep["a"].rating)
    alone = bradley_terry(["a", "b", "idle"], [Outcome("a", "b", 1.0)])
    assert np.isnan(alone["a"].low) and alone["a"].rating > 0 and np.isnan(alone["idle"].rating)


def game(right: int, left: int, truncated: bool = False) -> GameResult:
    return GameResult({"right": right, "left": left}, steps=100, truncated=truncated, wall_s=0.1)


def test_standings_and_head_to_head_from_stored_matches():
    config = TournamentConfig(
        ("a", "b", "cpu"), games=2, seed=0, rules=GameRules(2, 100, timing="simultaneous"), learn=False
    )
    tournament = StoredTournament(1, config, config.digest(), "2026-01-01T00:00:00+00:00", "test")
    matches = [
        MatchRecord("a", "b", 1, [game(2, 0), game(1, 1, truncated=True)], 1.0),
        MatchRecord("b", "a", 2, [game(0, 2), game(2, 1)], 1.0),
        MatchRecord("a", "cpu", 3, [game(2, 1) for _ in range(3)] + [game(0, 2)], 1.0),
        MatchRecord("b", "cpu", 4, [], 1.0, "Traceback\nIndexError: boom"),
    ]
    matches[0].games[0].stats = {"right": {"share": 0.5}, "left": {}}
    matches[2].games[0].stats = {"right": {"share": 1.0}}
    report = tally(tournament, matches, scheduled=4)
    assert [s.player for s in report.standings] == ["a", "b", "cpu"]
    a, b, cpu = report.standings
    assert (a.tally.record, a.tally.points_for, a.tally.points_against) == ("5-1-2", 12, 8)
    assert (b.tally.record, b.tally.points_for, b.tally.points_against) == ("1-1-2", 3, 6)
    assert (cpu.tally.record, cpu.tally.points_for, cpu.tally.points_against) == ("1-0-3", 5, 6)
    assert a.mean_reward == pytest.approx(4 / 8) and a.reward_low <= a.mean_reward <= a.reward_high
    assert a.stats == {"share": 0.75} and b.stats == {}
    assert report.head_to_head["a", "b"].record == "2-1-1" and report.head_to_head["b", "a"].record == "1-1-2"
    assert report.head_to_head["b", "cpu"].rewards == []
    assert report.scheduled == 4 and report.failed == [matches[3]]
