"""Two corners of "nothing lost, no traceback": the temporary files a killed atomic writer leaves are
cleared by the next write of the same target (and a live writer's never are), and ``arena replay`` refuses
a ``--video`` that would replace its results file or something that is not a regular file, and shows specs
as typed, never as Rich markup."""

from __future__ import annotations

import os
import random
import signal
import time
from pathlib import Path

import pytest

from agents import registry
from arena.core import files
from arena.core.files import PARTIAL
from tests.helpers import arena, partials, refused

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses


def stale_partial(target: Path, random_part: str = "killed01") -> Path:
    """A temporary file as a writer of ``target`` killed mid-write leaves it."""
    path = target.parent / f".{target.name}.{random_part}{PARTIAL}{target.suffix}"
    path.write_bytes(b"half a file")
    return path


# -- temporary files of killed writers -------------------------------------------------------------------------


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_a_writer_killed_in_a_loop_leaves_the_old_or_the_new_file_and_never_piles_up_temporaries(
    tmp_path: Path,
) -> None:
    """A writer saves version 0, 1, 0, 1... over one path and is SIGKILLed at random moments, over and over:
    the path always holds one whole version, and each writer clears what the one killed before it left,
    so there is never more than one temporary file; the next write clears that one too."""
    versions = [bytes([version]) * 4_000_000 for version in (0, 1)]
    target = tmp_path / "results.json"
    rng = random.Random(0)
    seen, mid_write, kills = set(), 0, 0
    while (seen != {0, 1} or mid_write < 3) and kills < 100:
        kills += 1
        child = os.fork()
        if child == 0:  # the writer: saves until it is killed
            try:
                while True:
                    for version in versions:
                        files.write_bytes(target, version)
            finally:
                os._exit(1)
        time.sleep(rng.uniform(0.02, 0.3))
        os.kill(child, signal.SIGKILL)
        os.waitpid(child, 0)
        if target.exists():
            content = target.read_bytes()
            assert content in versions, f"a partial file of {len(content)} bytes"
            seen.add(content[0])
        left = partials(tmp_path)
        assert len(left) <= 1, left  # the earlier kills' leftovers were removed by the writes after them
        mid_write += bool(left)
    assert seen == {0, 1} and mid_write >= 3
    files.write_bytes(target, b"final")
    assert target.read_bytes() == b"final" and partials(tmp_path) == []


def test_a_write_removes_only_the_stale_temporaries_of_its_own_target(tmp_path: Path) -> None:
    target = tmp_path / "[red] report.json"  # glob and markup characters in the name change nothing
    stale = [stale_partial(target), stale_partial(target, "k_2")]
    others = [
        stale_partial(tmp_path / "other.json"),  # another target's
        stale_partial(tmp_path / "[red] report.json.bak"),  # a longer name with the same start
        tmp_path / f"notes{PARTIAL}",  # not named as a temporary file is
    ]
    others[-1].write_text("mine")
    files.write_text(target, "{}")
    assert target.read_text() == "{}"
    assert not any(path.exists() for path in stale)
    assert all(path.exists() for path in others)


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_a_live_writers_temporary_file_is_never_removed(tmp_path: Path) -> None:
    """Another process writing the same target, or clearing the folder, leaves a live writer's temporary
    file alone (it holds a lock the kernel drops only when the writer ends), and the live write still
    lands."""
    target = tmp_path / "video.mp4"
    stale = stale_partial(target)
    with files.temporary_beside(target) as live:
        live.write_bytes(b"new video, still being written")
        child = os.fork()
        if child == 0:
            try:
                files.write_bytes(target, b"another writer's")
                files.remove_partials(tmp_path)
            finally:
                os._exit(0)
        os.waitpid(child, 0)
        assert live.exists() and not stale.exists()
        assert target.read_bytes() == b"another writer's"
        assert files.remove_partials(tmp_path) == []  # in this process too
        assert live.exists()
        files.commit(live, target)
    assert target.read_bytes() == b"new video, still being written"
    assert partials(tmp_path) == []


def test_clearing_a_folder_removes_what_killed_writers_left(tmp_path: Path) -> None:
    (tmp_path / "plots").mkdir()
    stale = [stale_partial(tmp_path / "a.json"), stale_partial(tmp_path / "plots" / "b.png")]
    assert sorted(files.remove_partials(tmp_path)) == sorted(stale)
    assert partials(tmp_path) == []


# -- arena replay ------------------------------------------------------------------------------------------------


WIDE = {"COLUMNS": "200"}  # a terminal wide enough for every spec and path to stay on its line
CLOSING, RED = "tracker@[/]x.json", "tracker@[red]/t.json"  # a closing tag, and a style, in checkpoint paths


@pytest.fixture(scope="module")
def marked_up(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A folder with a finished tournament (``t.db``) of two players whose specs look like Rich markup."""
    folder = tmp_path_factory.mktemp("replay")
    for name in ("[", "[red]"):
        (folder / name).mkdir()
    registry.create("tracker").save(folder / "[" / "]x.json")
    registry.create("tracker").save(folder / "[red]" / "t.json")
    previous = Path.cwd()
    os.chdir(folder)
    try:
        result = arena("tournament", "--agents", f"{CLOSING},{RED}", "--games", "1", "--points", "1",
                       "--max-steps", "2000", "--workers", "1", "--db", "t.db", env=WIDE)  # fmt: skip
    finally:
        os.chdir(previous)
    assert result.exit_code == 0, result.output
    return folder


def test_replay_shows_specs_and_paths_as_typed(marked_up: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(marked_up)
    listing = arena("replay", "t.db", env=WIDE)
    assert listing.exit_code == 0, listing.output
    assert CLOSING in listing.stdout and RED in listing.stdout
    video = Path("[red]") / "[bold]game.mp4"
    again = arena("replay", "t.db", "1/1", "--video", video, env=WIDE)
    assert again.exit_code == 0, again.output
    assert "the same game" in again.stdout
    assert CLOSING in again.stdout and RED in again.stdout
    assert f"video written to {video}" in again.stdout
    assert (marked_up / video).stat().st_size > 0


def test_replay_refuses_a_video_that_is_its_results_file_or_not_a_regular_file(
    marked_up: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(marked_up)
    db = Path("t.db")
    before = db.read_bytes()
    refused(arena("replay", db, "1/1", "--video", db, env=WIDE), "already exists")
    refused(arena("replay", db, "1/1", "--video", db, "--overwrite", env=WIDE), "the results file and --video")
    link = Path("link.mp4")
    link.symlink_to(db.resolve())
    refused(arena("replay", db, "1/1", "--video", link, "--overwrite", env=WIDE), "the results file and --video")
    refused(arena("replay", db, "1/1", "--video", Path("[red]"), env=WIDE), "is a directory")
    fifo = Path("fifo.mp4")
    os.mkfifo(fifo)
    for extra in ((), ("--overwrite",)):
        refused(arena("replay", db, "1/1", "--video", fifo, *extra, env=WIDE), "not a regular file")
    if Path("/dev/null").exists():
        refused(arena("replay", db, "1/1", "--video", "/dev/null", "--overwrite", env=WIDE), "not a regular file")
    refused(arena("replay", db, "1/1", "--video", "-", env=WIDE), "standard output")
    assert db.read_bytes() == before and link.is_symlink() and fifo.is_fifo()
    assert partials(marked_up) == []
