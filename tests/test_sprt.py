"""The sequential probability ratio test: its LLR, its bounds, and `arena play --sprt` stopping early."""

from __future__ import annotations

import json
import math

import pytest

from arena.cli.app import app
from tests.helpers import runner
from tournaments.results.sprt import SPRT, SPRTError, wins_draws_losses


def test_llr_is_the_trinomial_gsprt_approximation():
    test = SPRT(elo0=0, elo1=50)
    wins, draws, losses = 30, 10, 20
    n, score = 60, (30 + 5) / 60
    variance = (30 * (1 - score) ** 2 + 10 * (0.5 - score) ** 2 + 20 * score**2) / n
    s0, s1 = 0.5, 1 / (1 + 10 ** (-50 / 400))
    assert test.llr(wins, draws, losses) == pytest.approx(n * (s1 - s0) * (2 * score - s0 - s1) / (2 * variance))
    assert test.bounds == pytest.approx((math.log(0.05 / 0.95), math.log(0.95 / 0.05)))
    assert test.llr(0, 0, 0) == 0.0 and test.decision(0, 0, 0) is None
    assert test.llr(5, 0, 5) < 0 < test.llr(9, 0, 1)  # an even score favours elo0 = 0 over elo1 = 50


def test_a_one_sided_series_is_decided_both_ways():
    test = SPRT()
    assert test.decision(12, 0, 0) == "H1" and test.decision(0, 0, 12) == "H0" and test.decision(1, 0, 0) is None


@pytest.mark.parametrize("text", ["elo0=50,elo1=0", "alpha=0.7", "elo1=nan", "gamma=1", "elo0=x"])
def test_bad_specifications_are_refused(text):
    with pytest.raises(SPRTError):
        SPRT.parse(text)


def test_wins_draws_losses_counts_game_rewards():
    assert wins_draws_losses([3, 0, -1, 2]) == (2, 1, 1)


def test_tracker_vs_random_is_decided_in_fewer_games_than_a_fixed_20_game_match(tmp_path):
    out = tmp_path / "sprt.json"
    args = ["play", "tracker", "vs", "random", "--games", "20", "--points", "3", "--json", str(out)]
    result = runner.invoke(app, [*args, "--sprt", "elo0=0,elo1=50,alpha=0.05,beta=0.05"])
    assert result.exit_code == 0, result.output
    sprt = json.loads(out.read_text())["sprt"]
    assert sprt["decision"] == "H1" and sprt["games"] < 20 and sprt["llr"] >= sprt["bounds"][1]
    assert len(json.loads(out.read_text())["match"]["games"]) == sprt["games"]
    assert "H1 accepted" in result.output


def test_a_bad_sprt_option_is_one_line_and_exit_code_2():
    result = runner.invoke(app, ["play", "tracker", "vs", "random", "--sprt", "elo0=9,elo1=1"])
    assert result.exit_code == 2 and "elo0 < elo1" in result.output
