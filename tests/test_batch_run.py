"""A real batch (emulator, process pool, SQLite store): its outputs, resuming it, and its report in Chromium."""

from __future__ import annotations

import json
import shutil
import sqlite3
import subprocess
import tomllib
from html.parser import HTMLParser
from pathlib import Path

import pytest

from arena.cli.app import app
from arena.core.folders import FolderError
from tests.helpers import runner
from tournaments.batch.config import parse_config
from tournaments.batch.run import run_batch
from tournaments.competitions.executors import LocalExecutor, run_job
from tournaments.competitions.roundrobin import load_report

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses

CONFIG = """\
workers = 2

[[jobs]]
kind = "tournament"
name = "scripted"
players = ["tracker", "random", "cpu"]
points = 1

[[jobs]]
kind = "tournament"
name = "rematch"
players = ["tracker", "random"]
seed = 7
points = 1

[[jobs]]
kind = "play"
name = "tracker-vs-random"
players = ["tracker", "random"]
games = 3
seed = 1
points = 1
"""


def batch(out: Path, text: str = CONFIG) -> tuple[int, list[str]]:
    lines: list[str] = []
    failed = run_batch(parse_config(tomllib.loads(text)), text, out, "test batch", lines.append)
    return failed, lines


def store_rows(db: Path) -> list[tuple]:
    with sqlite3.connect(db) as connection:
        return connection.execute(
            "SELECT tournament_id, right_spec, left_spec, seed, right_points, left_points, steps FROM match"
            " JOIN game ON game.match_id = match.id ORDER BY tournament_id, right_spec, left_spec, game_index"
        ).fetchall()


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("batch") / "out"
    failed, _ = batch(out)
    assert failed == 0
    return out


def test_a_batch_writes_the_store_json_plots_and_report(finished: Path) -> None:
    assert sorted(p.name for p in finished.iterdir() if not p.name.startswith("results.sqlite-")) == [
        ".arena-run", "batch.toml", "plots", "rematch.json", "report.html", "results.sqlite", "results.sqlite.lock",
        "scripted.json", "tracker-vs-random.json",
    ]  # fmt: skip
    assert sorted(p.name for p in (finished / "plots").iterdir()) == [
        "rematch-head-to-head.png", "rematch-ratings.png", "scripted-head-to-head.png", "scripted-ratings.png",
        "tracker-vs-random-games.png",
    ]  # fmt: skip
    for png in (finished / "plots").iterdir():
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # both tournament jobs live in the one store: 3 + 1 pairs; a pair without cpu plays two matches
    first, second = (load_report(finished / "results.sqlite", tournament) for tournament in (1, 2))
    assert (first.scheduled, len(first.matches), second.scheduled, len(second.matches)) == (4, 4, 2, 2)
    scripted = json.loads((finished / "scripted.json").read_text())
    assert scripted["job"]["players"] == ["tracker", "random", "cpu"]
    assert {row["player"] for row in scripted["standings"]} == {"tracker", "random", "cpu"}
    play = json.loads((finished / "tracker-vs-random.json").read_text())["match"]
    assert (play["right"], play["left"], play["seed"], len(play["games"])) == ("tracker", "random", 1, 3)
    assert all(max(game["points"].values()) == 1 for game in play["games"])


def test_rerunning_resumes_from_the_store_and_adds_nothing(finished: Path) -> None:
    before = store_rows(finished / "results.sqlite")
    play_before = json.loads((finished / "tracker-vs-random.json").read_text())["match"]
    failed, lines = batch(finished)
    assert failed == 0
    assert "scripted: tournament 1, resumed: 4 of 4 matches already in results.sqlite" in lines
    assert "rematch: tournament 2, resumed: 2 of 2 matches already in results.sqlite" in lines
    assert any(line.startswith("tracker-vs-random: resumed") for line in lines)
    assert store_rows(finished / "results.sqlite") == before
    assert json.loads((finished / "tracker-vs-random.json").read_text())["match"] == play_before


def test_a_partly_played_batch_is_finished_with_the_same_results(finished: Path, tmp_path: Path) -> None:
    """Drop one stored match and the play job's JSON (as a killed run would leave them): the rerun plays
    exactly those again, with the results of the uninterrupted run."""
    out = tmp_path / "out"
    shutil.copytree(finished, out)
    with sqlite3.connect(out / "results.sqlite") as connection:
        (match_id,) = connection.execute("SELECT max(id) FROM match WHERE tournament_id = 1").fetchone()
        connection.execute("DELETE FROM game WHERE match_id = ?", (match_id,))
        connection.execute("DELETE FROM match WHERE id = ?", (match_id,))
    (out / "tracker-vs-random.json").unlink()
    _, lines = batch(out)
    assert "scripted: tournament 1, resumed: 3 of 4 matches already in results.sqlite" in lines
    assert sorted(store_rows(out / "results.sqlite")) == sorted(store_rows(finished / "results.sqlite"))
    replayed = json.loads((out / "tracker-vs-random.json").read_text())["match"]
    original = json.loads((finished / "tracker-vs-random.json").read_text())["match"]
    assert [g["points"] for g in replayed["games"]] == [g["points"] for g in original["games"]]


def test_other_jobs_in_the_same_output_folder_are_refused(finished: Path) -> None:
    before = store_rows(finished / "results.sqlite")
    with pytest.raises(FolderError, match="holds the results of other jobs"):
        batch(finished, CONFIG.replace("seed = 7", "seed = 8"))
    assert store_rows(finished / "results.sqlite") == before


def test_cli_writes_to_out_and_an_output_file_in_the_way_is_one_line(tmp_path: Path) -> None:
    config = tmp_path / "batch.toml"
    config.write_text('[[jobs]]\nkind = "play"\nname = "p"\nplayers = ["tracker", "cpu"]\npoints = 1\n')
    result = runner.invoke(app, ["batch", str(config), "--out", str(tmp_path / "out")])
    assert result.exit_code == 0, result.output
    assert (tmp_path / "out" / "p.json").is_file() and (tmp_path / "out" / "report.html").is_file()
    (tmp_path / "file").write_text("")
    result = runner.invoke(app, ["batch", str(config), "--out", str(tmp_path / "file")])
    assert result.exit_code == 2 and "is a file, not an output folder" in result.stderr


class _Tables(HTMLParser):
    """The captions and cell texts of every table of a page, and the sources of its images."""

    def __init__(self) -> None:
        super().__init__()
        self.captions: list[str] = []
        self.cells: list[str] = []
        self.sources: list[str] = []
        self._open: str | None = None

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        if tag in ("caption", "td", "th"):
            self._open = tag
            (self.captions if tag == "caption" else self.cells).append("")
        for name, value in attrs:
            if name in ("src", "href"):
                self.sources.append(value or "")

    def handle_endtag(self, tag: str) -> None:
        if tag == self._open:
            self._open = None

    def handle_data(self, data: str) -> None:
        if self._open is not None:
            (self.captions if self._open == "caption" else self.cells)[-1] += data


def test_the_report_renders_in_headless_chromium_with_its_tables(finished: Path) -> None:
    chromium = shutil.which("chromium")
    if chromium is None:
        pytest.skip("Debian's chromium is not installed (apt-get install -y chromium)")
    dom = subprocess.run(
        [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--dump-dom", (finished / "report.html").as_uri()],
        capture_output=True, text=True, timeout=120, check=True,
    ).stdout  # fmt: skip
    page = _Tables()
    page.feed(dom)
    assert [c.split(":")[0] for c in page.captions] == [
        "tournament 1", "head to head", "tournament 2", "head to head", "tracker (right) vs random (left), seed 1",
    ]  # fmt: skip
    assert {"player", "rating", "W-D-L", "tracker", "random", "cpu"} <= set(page.cells)
    assert len(page.sources) == 5 and all(src.startswith("data:image/png;base64,") for src in page.sources)
    assert 'kind = "tournament"' in dom  # the config that produced it


def test_a_failing_match_is_reported_and_the_exit_code_is_1(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The matches are played in this process (the pool's run replaced), so the patched match loop is the
    one that runs."""

    def broken_match(*_args: object, **_kwargs: object) -> None:
        raise RuntimeError("the emulator broke")

    monkeypatch.setattr("tournaments.competitions.schedule.play_match", broken_match)
    monkeypatch.setattr(LocalExecutor, "run", lambda _self, jobs: map(run_job, jobs))
    config = tmp_path / "batch.toml"
    config.write_text(
        '[[jobs]]\nkind = "tournament"\nname = "t"\nplayers = ["tracker", "cpu"]\npoints = 1\n'
        '[[jobs]]\nkind = "play"\nname = "p"\nplayers = ["tracker", "random"]\npoints = 1\n'
    )
    out = tmp_path / "out"
    result = runner.invoke(app, ["batch", str(config), "--out", str(out)])
    assert result.exit_code == 1
    assert "2 match(es) failed" in result.stdout
    assert not (out / "p.json").exists()  # a failed play job is played again by the next run
    report = (out / "report.html").read_text()
    assert "tracker vs cpu failed:\nTraceback" in report and "tracker vs random failed:\nTraceback" in report
    assert report.count("RuntimeError: the emulator broke") == 2


def test_a_pendulum_league_is_stored_reported_and_resumed(tmp_path: Path) -> None:
    text = '[[jobs]]\nkind = "pendulum"\nname = "league"\nplayers = ["mpc", "ql"]\n'
    text += "episodes = 2\nseeds = 1\nmax_steps = 200\n"
    out = tmp_path / "out"
    assert batch(out, text)[0] == 0
    league = json.loads((out / "league.json").read_text())["league"]
    assert [player["spec"] for player in league["players"]] == ["mpc", "ql"]
    assert all(len(player["runs"][0]) == 2 for player in league["players"])
    assert sorted(p.name for p in (out / "plots" / "league").iterdir()) == ["theta.png", "violations.png"]
    _, lines = batch(out, text)
    assert "league: resumed: the league is already in results.sqlite" in lines
    with sqlite3.connect(out / "results.sqlite") as connection:
        assert connection.execute("SELECT count(*) FROM league").fetchone() == (1,)
    assert json.loads((out / "league.json").read_text())["league"]["players"] == league["players"]
    report = (out / "report.html").read_text()
    assert report.count("data:image/png;base64,") == 2 and "pendulum league: 2 episodes" in report
