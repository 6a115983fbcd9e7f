"""The game's rules are one value (tournaments.play.rules.GameRules): checked when made, naming the field at
fault, in one canonical form, so that equal rules are one run; the CLI's options build it and name their
option when it is refused."""

from __future__ import annotations

from dataclasses import replace

import pytest

from arena.cli.app import app
from tests.helpers import runner
from tournaments.play.openings import OpeningBook
from tournaments.play.rules import DEFAULT_RULES, ConfigError, GameRules
from tournaments.results.configs import TournamentConfig


@pytest.mark.parametrize(
    ("changes", "field", "problem"),
    [
        ({"points_to_win": 0}, "points_to_win", "must be at least 1, got 0"),
        ({"points_to_win": 100}, "points_to_win", "must be at most 99, got 100"),
        ({"points_to_win": True}, "points_to_win", "must be int, got 'True'"),
        ({"max_steps": 0}, "max_steps", "must be at least 1, got 0"),
        ({"max_steps": 10**7 + 1}, "max_steps", "must be at most 10000000, got 10000001"),
        ({"openings": "book"}, "openings", "must be one of none, noop[:K], random[:K]; got 'book'"),
        ({"openings": "noop:0"}, "openings", "noop:K needs K in [1, 1000], got 0"),
        ({"sticky": 1.0}, "sticky", "must be a probability in [0, 1), got 1.0"),
        ({"sticky": float("nan")}, "sticky", "must be float, got 'nan'"),
        ({"timing": "sideways"}, "timing", "must be one of fair, simultaneous, got 'sideways'"),
    ],
)
def test_rules_out_of_bounds_are_refused_naming_the_field(changes, field, problem):
    with pytest.raises(ConfigError) as refused:
        GameRules(**changes)
    assert (refused.value.field, refused.value.problem) == (field, problem)
    assert str(refused.value) == f"{field} {problem}"


def test_the_defaults_are_the_papers_protocol_and_the_clis():
    assert GameRules(21, 16_000, "none", 0.0, "fair") == DEFAULT_RULES
    assert DEFAULT_RULES.book == OpeningBook() and not DEFAULT_RULES.has_openings


def test_openings_have_one_form_and_the_book_is_theirs():
    rules = GameRules(openings=" noop ", sticky=0.25)
    assert rules.openings == "noop:30" and rules == GameRules(openings="noop:30", sticky=0.25)
    assert rules.book == OpeningBook("noop", 30, 0.25) and rules.has_openings
    assert GameRules(openings="random").openings == "random:8"
    assert rules.from_power_on == GameRules()


def test_sticky_is_one_float_and_equal_rules_are_one_digest():
    for sticky in (0, -0.0, 0.0):
        rules = GameRules(sticky=sticky)
        assert type(rules.sticky) is float and str(rules.sticky) == "0.0" and rules == DEFAULT_RULES
    configs = [TournamentConfig(("mpc", "tracker"), 1, 0, GameRules(sticky=sticky), False) for sticky in (0, -0.0)]
    assert configs[0].digest() == configs[1].digest() == replace(configs[0], rules=GameRules()).digest()
    assert replace(configs[0], rules=GameRules(sticky=0.25)).digest() != configs[0].digest()


def test_rules_round_trip_through_their_dict_and_a_configs():
    rules = GameRules(3, 500, "random:4", 0.25, "simultaneous")
    assert rules.to_dict() == {"points_to_win": 3, "max_steps": 500, "openings": "random:4", "sticky": 0.25,
                               "timing": "simultaneous"}  # fmt: skip
    assert GameRules.from_dict(rules.to_dict()) == rules
    config = TournamentConfig(("mpc", "tracker"), 1, 0, rules, False)
    assert config.to_dict()["rules"] == rules.to_dict() and TournamentConfig.from_dict(config.to_dict()) == config
    for data in ({"points_to_win": 3}, rules.to_dict() | {"colour": "green"}, "noop:30"):
        with pytest.raises(ConfigError, match=r"^rules must be a dict of points_to_win, max_steps"):
            GameRules.from_dict(data)


@pytest.mark.parametrize(
    ("options", "said"),
    [
        (["--points", "0"], "--points must be at least 1, got 0"),
        (["--max-steps", "0"], "--max-steps must be at least 1, got 0"),
        (["--openings", "book"], "--openings must be one of none, noop[:K], random[:K]; got 'book'"),
        (["--sticky", "1"], "--sticky must be a probability in [0, 1), got 1.0"),
        (["--timing", "sideways"], "--timing must be one of fair, simultaneous, got 'sideways'"),
    ],
)
@pytest.mark.parametrize("command", [["play", "tracker", "vs", "cpu"], ["tournament", "--agents", "tracker,cpu"],
                                     ["train", "ql"], ["experiment", "fig3"]])  # fmt: skip
def test_every_command_names_its_rule_option_in_one_line(tmp_path, command, options, said):
    result = runner.invoke(app, [*command, *options], catch_exceptions=False)
    assert result.exit_code == 2
    assert result.stderr.strip().splitlines() == [f"error: {said}"]


def test_a_training_config_stores_every_choice_as_what_it_is():
    """One spelling for every value: the right seat, games in turn and envs in this process are stored as
    themselves, not as None meaning a default."""
    from tournaments.competitions.training.config import training_config

    stored = training_config("ql", "cpu", 1, None, 0).to_dict()
    assert (stored["sides"], stored["sampling"], stored["env_process"]) == ("right", "cycle", False)
