"""Players as values (:mod:`agents.entrants`): a spec is resolved once into an entrant, checked with one
strength, and a checkpoint that is missing, or a folder where a file should be, is one line from every
command that reads one; a batch's play job is keyed by its players' checkpoint digests."""

from __future__ import annotations

import hashlib
import json
import shutil

import pytest

from agents import registry
from agents.base import CheckpointError
from agents.entrants import ATARI_CPU, Player, resolve
from agents.shipped import shipped_checkpoint
from tests.helpers import TWO_JOBS_BATCH, arena, refused


def test_a_spec_resolves_to_its_canonical_player_with_its_checkpoint_file_and_digest(tmp_path, monkeypatch):
    shipped = shipped_checkpoint("pong", "ql", "")
    assert shipped is not None
    copy = tmp_path / "ql.ckpt"
    shutil.copyfile(shipped, copy)
    monkeypatch.chdir(tmp_path)
    player = resolve("ql( alpha=0.50 )@ql.ckpt")
    assert isinstance(player, Player) and player.name == "ql"
    assert player.spec == "ql(alpha=0.5)@ql.ckpt" and player.checkpoint == copy.absolute()
    assert player.digest == hashlib.sha256(copy.read_bytes()).hexdigest()[:16]
    assert resolve("ql").checkpoint == shipped.absolute() and resolve("ql").digest == player.digest
    assert resolve("tracker(deadzone=2.0)") == resolve("tracker( deadzone=2 )") == Player("tracker", "pong", None, "")
    assert resolve("cpu") is ATARI_CPU and resolve("cpu").digest == ""
    folder = tmp_path / "stored"
    folder.mkdir()
    assert resolve("ql@../ql.ckpt", folder=folder).checkpoint == folder / "../ql.ckpt"  # a stored spec's folder


@pytest.mark.parametrize("where", ["missing", "folder"])
def test_a_missing_checkpoint_or_a_folder_in_its_place_is_one_line(tmp_path, where):
    path = tmp_path / "q.ckpt"
    if where == "folder":
        path.mkdir()
    what = "does not exist" if where == "missing" else "is not a file"
    with pytest.raises(CheckpointError, match=what):
        resolve(f"ql@{path}")
    refused(arena("train", "ql", "--vs", f"ql@{path}", "--episodes", "1", "--out", tmp_path / "run"), what)
    refused(arena("experiment", "fig3", "--vs", f"ql@{path}", "--out", tmp_path / "fig3"), what)
    refused(arena("play", "tracker", "vs", f"ql@{path}"), what)


def test_replaying_a_game_whose_checkpoint_was_deleted_is_one_line(tmp_path):
    shipped = shipped_checkpoint("pong", "ql", "")
    assert shipped is not None
    checkpoint = tmp_path / "q.ckpt"
    shutil.copyfile(shipped, checkpoint)
    db = tmp_path / "t.db"
    played = arena("tournament", "--agents", f"ql@{checkpoint},tracker", "--games", "1", "--points", "1", "--db", db)
    assert played.exit_code == 0, played.output
    checkpoint.unlink()
    refused(arena("replay", db, "1/1"), "does not exist", str(checkpoint))


def test_a_play_job_is_played_again_when_a_players_checkpoint_changed(tmp_path):
    """A batch's play job names its players' checkpoint digests in its JSON: rerun with the same checkpoint it
    is read back; with another one in the same file it is another match, played and written again."""
    shipped = shipped_checkpoint("pong", "ql", "")
    assert shipped is not None
    checkpoint = tmp_path / "q.ckpt"
    shutil.copyfile(shipped, checkpoint)
    config = tmp_path / "batch.toml"
    config.write_text(
        TWO_JOBS_BATCH.replace(
            'players = ["tracker", "random"]\ngames = 2', f'players = ["tracker", "ql@{checkpoint}"]\ngames = 1', 1
        )
    )
    out = tmp_path / "out"
    first = arena("batch", config, "--out", out)
    assert first.exit_code == 0, first.output
    document = json.loads((out / "match.json").read_text())
    assert document["checkpoints"] == {"tracker": "", f"ql@{checkpoint}": resolve(f"ql@{checkpoint}").digest}
    again = arena("batch", config, "--out", out)
    assert again.exit_code == 0 and "match: resumed: already played" in again.output, again.output
    registry.create("ql@fresh").save(checkpoint)  # another Q-table in the same file
    retrained = arena("batch", config, "--out", out)
    assert retrained.exit_code == 0, retrained.output
    assert "not those match.json was played with: playing it again" in retrained.output
    assert (
        json.loads((out / "match.json").read_text())["checkpoints"][f"ql@{checkpoint}"]
        != document["checkpoints"][f"ql@{checkpoint}"]
    )
