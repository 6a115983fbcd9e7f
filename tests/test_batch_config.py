"""The batch config is refused before anything runs, with the key that is wrong (tournaments.batch.config)."""

from __future__ import annotations

from pathlib import Path

import pytest

from arena.cli.app import app
from tests.helpers import runner
from tournaments.batch.config import BatchConfigError, PlayJob, TournamentJob, load_config, parse_config

EXAMPLE = Path(__file__).parent.parent / "examples" / "batch.toml"


def tournament(**changes: object) -> dict[str, object]:
    return {"kind": "tournament", "name": "t", "players": ["tracker", "random"]} | changes


def play(**changes: object) -> dict[str, object]:
    return {"kind": "play", "name": "p", "players": ["tracker", "cpu"]} | changes


def pendulum(**changes: object) -> dict[str, object]:
    return {"kind": "pendulum", "name": "l", "players": ["mpc", "ql"]} | changes


@pytest.mark.parametrize(
    ("document", "message"),
    [
        ({"jobs": [tournament(), play(games=0)]}, "jobs[1].games: must be ≥ 1, got 0"),
        ({"jobs": [tournament(gmes=2)]}, "jobs[0].gmes: unknown key"),
        ({"jobs": [tournament()], "worker": 2}, "worker: unknown key"),
        ({"jobs": [tournament(games="2")]}, "jobs[0].games: input should be a valid integer, got '2'"),
        ({"jobs": [tournament(learn=1)]}, "jobs[0].learn: input should be a valid boolean, got 1"),
        ({"jobs": [tournament(players=["tracker", "trackr"])]}, "jobs[0].players[1]: unknown pong agent 'trackr'"),
        ({"jobs": [play(players=["random(speed=2)", "cpu"])]}, "jobs[0].players[0]: agent 'random' has no parameter"),
        ({"jobs": [tournament(players=["tracker", "tracker"])]}, "jobs[0].players: player tracker given more"),
        ({"jobs": [tournament(players=["tracker"])]}, "jobs[0].players: a tournament needs at least two"),
        ({"jobs": [play(players=["tracker", "random", "cpu"])]}, "jobs[0].players: takes at most 2, got 3"),
        ({"jobs": [play(players=["cpu", "tracker"])]}, "jobs[0].players: the Atari CPU always plays the left paddle"),
        ({"jobs": [play(kind="league")]}, "jobs[0].kind: must be one of pendulum, play, tournament, got 'league'"),
        ({"jobs": [pendulum(players=["mpc", "tracker"])]}, "jobs[0].players[1]: unknown pendulum agent 'tracker'"),
        ({"jobs": [pendulum(players=["mpc", "mpc"])]}, "jobs[0].players: player mpc given more than once"),
        ({"jobs": [pendulum(episodes=0)]}, "jobs[0].episodes: must be ≥ 1, got 0"),
        ({"jobs": [pendulum(games=2)]}, "jobs[0].games: unknown key"),
        ({"jobs": [{"name": "x", "players": ["tracker", "cpu"]}]}, "jobs[0].kind: missing"),
        ({"jobs": [play(name="my job")]}, "jobs[0].name: use letters, digits"),
        ({"jobs": [play(), play()]}, "jobs: job names must be unique; repeated: p"),
        ({"jobs": []}, "jobs: needs at least 1, got 0"),
        ({}, "jobs: missing (required)"),
        ({"jobs": [tournament()], "workers": 0}, "workers: must be ≥ 1, got 0"),
        ({"jobs": [tournament()], "backend": "spark"}, "backend: input should be 'local' or 'ray', got 'spark'"),
        ({"jobs": [tournament()], "address": "ray://head:10001"}, 'address: only used with backend = "ray"'),
    ],
)
def test_a_bad_config_is_refused_naming_the_key(document: dict[str, object], message: str) -> None:
    with pytest.raises(BatchConfigError) as refused:
        parse_config(document, "batch.toml")
    assert str(refused.value).startswith(f"batch.toml: {message}")


def test_every_problem_is_counted_in_the_one_line() -> None:
    with pytest.raises(BatchConfigError, match=r"jobs\[0\]\.games: must be ≥ 1, got 0 \(and 2 more problems\)$"):
        parse_config({"jobs": [tournament(games=0, points=0, seed="x")]})


def test_defaults_and_kinds() -> None:
    config = parse_config({"jobs": [tournament(), play(games=3)]})
    assert (config.out, config.workers, config.backend, config.address) == ("out/batch", 1, "local", None)
    first, second = config.jobs
    assert isinstance(first, TournamentJob)
    assert (first.games, first.seed, first.points, first.learn) == (1, 0, 21, False)
    assert isinstance(second, PlayJob) and second.games == 3


def test_the_example_config_is_valid() -> None:
    config, text = load_config(EXAMPLE)
    assert [job.kind for job in config.jobs] == ["tournament", "play", "pendulum"]
    assert text == EXAMPLE.read_text()


def test_unreadable_or_malformed_files_are_refused(tmp_path: Path) -> None:
    with pytest.raises(BatchConfigError, match="cannot read"):
        load_config(tmp_path / "missing.toml")
    broken = tmp_path / "broken.toml"
    broken.write_text("jobs = [\n")
    with pytest.raises(BatchConfigError, match=r"broken\.toml: not valid TOML"):
        load_config(broken)


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ('[[jobs]]\nkind = "play"\nname = "p"\nplayers = ["tracker", "cpu"]\ngames = 2\nseeds = 3\n', "jobs[0].seeds"),
        ('[[jobs]]\nkind = "play"\nname = "p"\nplayers = ["tracker", "cpu"]\ngames = 2.5\n', "jobs[0].games"),
        ('[[jobs]]\nkind = "play"\nname = "p"\nplayers = ["trackr", "cpu"]\n', "jobs[0].players[0]: unknown"),
    ],
)
@pytest.mark.slow
def test_cli_refuses_a_bad_config_with_one_line_and_exit_code_2(tmp_path: Path, body: str, message: str) -> None:
    config = tmp_path / "batch.toml"
    config.write_text(body)
    out = tmp_path / "out"
    result = runner.invoke(app, ["batch", str(config), "--out", str(out)])
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and message in lines[0]
    assert not out.exists()  # nothing ran, nothing was written
