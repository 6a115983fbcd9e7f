"""Openings: distinct, seeded, reproducible starts; both sides of a pairing play each one (game pairs);
statistics over distinct games and pairs, never replays; a stored game replays from its opening."""

from __future__ import annotations

import pytest

from agents.entrants import resolve
from arena.cli.app import app
from tests.helpers import runner
from tournaments.competitions.executors import LocalExecutor
from tournaments.competitions.roundrobin import load_report, run_tournament
from tournaments.play.match import GameResult, play_match
from tournaments.play.openings import OpeningBook, OpeningError
from tournaments.play.rules import GameRules
from tournaments.results.configs import TournamentConfig
from tournaments.results.records import MatchRecord
from tournaments.results.standings import Pairing, tally
from tournaments.results.store import ResultStore, StoredTournament


def fingerprints(openings: str = "none", sticky: float = 0.0, games: int = 5) -> list[str | None]:
    """The games' fingerprints of mpc against tracker, simultaneously timed: there these two players score
    within a few hundred steps (on the fair timing they rally for thousands), and openings do the same under
    either timing."""
    match = play_match(
        resolve("mpc"),
        resolve("tracker"),
        games,
        0,
        GameRules(2, openings=openings, sticky=sticky, timing="simultaneous"),
    )
    return [game.fingerprint for game in match.games]


def test_books_parse_and_refuse_what_is_not_an_opening():
    assert str(OpeningBook.parse("noop")) == "noop:30" and str(OpeningBook.parse("random:4")) == "random:4"
    assert OpeningBook.parse("none", 0.25).sticky == 0.25
    for text, sticky in (("book", 0.0), ("noop:x", 0.0), ("noop:0", 0.0), ("none", 1.0), ("none", float("nan"))):
        with pytest.raises(OpeningError):
            OpeningBook.parse(text, sticky)


def test_noop_starts_give_a_match_distinct_frame_counts_reproducibly():
    book = OpeningBook.parse("noop:30")
    counts = [book.opening(7, index)["noop_steps"] for index in range(31)]
    assert sorted(counts) == list(range(31)) and counts == [book.opening(7, i)["noop_steps"] for i in range(31)]
    assert book.opening(8, 0) != book.opening(7, 0) or book.opening(8, 1) != book.opening(7, 1)
    assert OpeningBook().opening(7, 0) is None


@pytest.mark.slow
def test_without_openings_deterministic_players_replay_one_game_and_with_them_they_do_not():
    replays = fingerprints()
    assert len(set(replays)) < len(replays)  # the paper's protocol: the same game again
    assert len(set(fingerprints("noop:30"))) == 5
    assert len(set(fingerprints("none", 0.25))) == 5


@pytest.mark.slow
def test_the_same_opening_seed_gives_the_same_games():
    assert fingerprints("noop:30", 0.25) == fingerprints("noop:30", 0.25)


@pytest.mark.slow
def test_a_tournament_plays_game_pairs_and_counts_distinct_games(tmp_path):
    config = TournamentConfig(
        ("mpc", "tracker", "random"), 5, 0, GameRules(2, 2000, "noop:30", 0.0, "simultaneous"), False
    )
    db = tmp_path / "t.db"
    run_tournament(db, config, LocalExecutor(workers=1))
    report = load_report(db)
    with ResultStore(db, readonly=True) as store:
        matches = {m.key: m for m in store.matches(store.tournament().id)}
    for first, second in (("mpc", "tracker"), ("mpc", "random"), ("tracker", "random")):
        there, back = matches[first, second], matches[second, first]
        assert [g.opening for g in there.games] == [g.opening for g in back.games]  # both sides, each opening
        pairing = report.pairings[tuple(sorted((first, second)))]
        assert pairing.games == 10 and pairing.distinct >= 0.95 * pairing.games
        assert sum(pairing.pentanomial) == 5


def _game(right: int, left: int, fingerprint: str) -> GameResult:
    return GameResult({"right": right, "left": left}, steps=100, truncated=False, wall_s=0.1, fingerprint=fingerprint)


@pytest.mark.slow
def test_replays_do_not_narrow_a_confidence_interval():
    config = TournamentConfig(("a", "b"), 4, 0, GameRules(2, 100, timing="simultaneous"), False)
    tournament = StoredTournament(1, config, config.digest(), "2026-01-01T00:00:00+00:00", "test")
    games = [_game(2, 0, "w1"), _game(0, 2, "l1"), _game(2, 1, "w2"), _game(1, 2, "l2")]
    once = [MatchRecord("a", "b", 1, games, 1.0)]
    copies = [MatchRecord("a", "b", 1, [g for g in games for _ in range(5)], 1.0)]  # each game replayed 5 times
    a_once, a_copies = (next(s for s in tally(tournament, m, 1).standings if s.player == "a") for m in (once, copies))
    assert (a_copies.reward_low, a_copies.reward_high) == (a_once.reward_low, a_once.reward_high)
    assert (a_copies.rating.low, a_copies.rating.high) == (a_once.rating.low, a_once.rating.high)
    assert tally(tournament, copies, 1).pairings["a", "b"].distinct == 4 and a_copies.tally.wins == 10


@pytest.mark.slow
def test_a_stored_game_replays_from_its_opening_exactly(tmp_path):
    db = tmp_path / "r.db"
    played = runner.invoke(app, ["tournament", "--agents", "tracker,cpu", "--games", "2", "--points", "2", "--db", db])
    assert played.exit_code == 0, played.output
    listing = runner.invoke(app, ["replay", str(db)])
    assert listing.exit_code == 0 and "1/4" in listing.stdout and "noop_steps" in listing.stdout
    for label in ("1/1", "1/3"):
        again = runner.invoke(app, ["replay", str(db), label])
        assert again.exit_code == 0, again.output
        assert "the same game" in again.stdout
    refused = runner.invoke(app, ["replay", str(db), "9/1"])
    assert refused.exit_code == 2 and "no game 9/1" in refused.output


@pytest.mark.slow
def test_training_keeps_the_papers_protocol_by_default_and_takes_openings_as_an_option():
    from tournaments.competitions.experiments import TrainingJob
    from tournaments.competitions.training.config import training_config
    from tournaments.competitions.training.loop import train
    from tournaments.results.configs import ExperimentConfig

    paper = training_config("ql", "tracker", episodes=2, steps=None, seed=0, rules=GameRules(1, 400))
    assert (paper.rules.openings, paper.rules.sticky) == ("none", 0.0)
    opened = training_config("ql", "tracker", episodes=2, steps=None, seed=0, rules=GameRules(1, 400, "random:4", 0.25))
    assert (opened.rules.openings, opened.rules.sticky) == ("random:4", 0.25) and opened.digest() != paper.digest()
    curve = [(point.game_reward, point.steps) for point in train(opened).curve]
    assert curve == [(point.game_reward, point.steps) for point in train(opened).curve]  # reproducible
    assert curve != [(point.game_reward, point.steps) for point in train(paper).curve]
    experiment = ExperimentConfig("fig3", 2, GameRules(1, 400, "random:4", 0.25, "fair"), "tracker")
    job = TrainingJob(experiment.training("ql", 0))
    assert [(row["game_reward"], row["steps"]) for row in job.run().rows] == curve  # arena experiment --openings


def _scoreless_pairing(openings: str) -> tuple[Pairing, list[MatchRecord]]:
    """mpc against tracker both ways, five games each, 0-0 at a step cap of 60 (arena tournament --agents
    mpc,tracker --games 5 --seed 3 --max-steps 60 --points 1 --openings OPENINGS): the pairing's evidence."""
    rules = GameRules(1, 60, openings, 0.0, "fair")
    config = TournamentConfig(("mpc", "tracker"), 5, 3, rules, False)
    tournament = StoredTournament(1, config, config.digest(), "2026-01-01T00:00:00+00:00", "test")
    matches = [MatchRecord(right, left, 3, play_match(resolve(right), resolve(left), 5, 3, rules).games, 1.0)
               for right, left in (("mpc", "tracker"), ("tracker", "mpc"))]  # fmt: skip
    scores = {(game.points["right"], game.points["left"], game.steps) for match in matches for game in match.games}
    assert scores == {(0, 0, 60)}
    return tally(tournament, matches, 2).pairings["mpc", "tracker"], matches


@pytest.mark.slow
def test_games_without_a_point_count_as_one_only_if_they_are_the_same_game():
    """From five openings the ten 0-0 games are ten games, not one a side (a game's fingerprint digested
    only its points, so every 0-0 game had the fingerprint of no points); without openings the
    deterministic players replay a game, and its replays count once."""
    opened, _ = _scoreless_pairing("noop:30")
    assert (opened.games, opened.distinct) == (10, 10)
    replayed, matches = _scoreless_pairing("none")
    assert len({game.fingerprint for game in matches[0].games}) == 1 and replayed.distinct < 10
