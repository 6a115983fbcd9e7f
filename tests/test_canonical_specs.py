"""Specs are canonicalised before they are compared, stored or shown (two spellings of one player are one
player), and never read as Rich markup."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from agents import registry
from agents.spec import parse_spec
from tests.helpers import (
    ONE_QUICK_GAME,
    arena,
    refused,
)

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses


def test_two_spellings_of_one_player_are_one_player() -> None:
    for spellings in (("tracker(deadzone=2)", "tracker( deadzone=2.0 )", "tracker"),
                      ("mprl(h_y=6)", "mprl(h_y=6.0)", "mprl( h_y = 6 , alpha=0.7)"),
                      ("dqn@fresh", "dqn(pretrained=false)"), ("ql@fresh", "ql(pretrained=false)"),
                      ("ql", "ql(epsilon=0)", "ql(pretrained=true)")):  # fmt: skip
        assert len({registry.canonical(spec) for spec in spellings}) == 1, spellings
    assert registry.canonical("dqn(lr=1e-5)") == "dqn(lr=1e-05)"
    assert registry.canonical("mprl(alpha=0.50)", "pendulum") == "mprl(alpha=0.5)"
    result = arena("tournament", "--agents", "tracker(deadzone=2),tracker( deadzone=2.0 ),random", *ONE_QUICK_GAME)
    refused(result, "given more than once", "tracker(deadzone=2)", "tracker( deadzone=2.0 )")
    refused(arena("pendulum", "--agents", "ql,ql(alpha=0.7)"), "distinct")


def test_the_documented_spellings_are_canonical_as_they_are() -> None:
    """Specs stored by earlier versions in their usual spelling keep it: results files and configs' digests
    stay as they were."""
    for spec in ("tracker", "mprl(h_y=6,r_agree=0.3,r_disagree=-0.1)", "dqn@runs/dqn/model.pt",
                 "ql(alpha=0.5)@runs/ql/qtable.npz", "tracker(deadzone=3)", "random(actions=2)"):  # fmt: skip
        assert registry.canonical(spec) == str(parse_spec(spec)) == spec


def test_a_checkpoint_for_the_atari_cpu_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "cpu.json"
    path.write_text("{}")
    refused(arena("play", "tracker", "vs", f"cpu@{path}"), "cpu takes no checkpoint")
    refused(arena("play", f"cpu@{path}", "vs", "tracker"), "cpu takes no checkpoint")
    refused(arena("tournament", "--agents", f"tracker,cpu@{path}", *ONE_QUICK_GAME), "cpu takes no checkpoint")


def test_a_league_stores_its_players_canonical() -> None:
    from tournaments.competitions.league import league_config

    assert league_config(["mpc( horizon=20 )"], 1, 1, 0, 50).agents == ("mpc",)


def test_specs_are_never_read_as_rich_markup(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """A checkpoint path with ``[/]`` (a closing tag) must not crash a tournament, and ``[red]`` must be shown
    as typed, in the tables, the live lines, the report and the error messages."""
    for folder in ("[", "[red]"):
        (tmp_path / folder).mkdir()
    registry.create("tracker").save(tmp_path / "[" / "]x.json")
    registry.create("tracker").save(tmp_path / "[red]" / "t.json")
    closing, red = f"tracker@{tmp_path}/[/]x.json", f"tracker@{tmp_path}/[red]/t.json"
    # two trackers may rally to the default cap of 20000 steps: the games are seeded from the specs, whose paths
    # differ from run to run
    result = arena("tournament", "--agents", f"{closing},{red}", *ONE_QUICK_GAME, "--max-steps", "2000",
                   "--db", tmp_path / "t.db", "--json", tmp_path / "t.json", "--stats")  # fmt: skip
    assert result.exit_code == 0, result.output
    # one line per finished match, the specs as stored (their paths relative to the results file)
    stored_closing, stored_red = "tracker@[/]x.json", "tracker@[red]/t.json"
    lines = result.stdout.splitlines()
    assert any(f"{stored_red} (right) vs {stored_closing} (left)" in line for line in lines), result.stdout
    report = json.loads((tmp_path / "t.json").read_text())
    assert {row["player"] for row in report["standings"]} == {stored_closing, stored_red}
    shown = arena("play", red, "vs", "random", "--points", "1", "--json", tmp_path / "p.json")
    assert shown.exit_code == 0, shown.output
    assert json.loads((tmp_path / "p.json").read_text())["match"]["right"] == red
    monkeypatch.chdir(tmp_path)
    shown = arena("play", "tracker@[red]/t.json", "vs", "random", "--points", "1")
    assert shown.exit_code == 0 and "tracker@[red]/t.json (right) vs random (left)" in shown.stdout
    refused(arena("play", "tracker@[red]/absent.json", "vs", "random"), "[red]/absent.json")
    refused(arena("play", "[/]", "vs", "random"), "'[/]'")
