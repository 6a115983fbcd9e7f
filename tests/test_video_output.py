"""A video is put in place only once it is read back whole: OpenCV's writer ignores write errors, so on a full
disk ``arena play --video`` must fail in one line and leave the earlier video as it was."""

from __future__ import annotations

from pathlib import Path

import pytest

from arena.core import files
from arena.core.files import OutputError
from tests.helpers import cli, in_mount_namespace, partials, refused_process, replace_stderr

pytestmark = pytest.mark.slow  # plays whole games, trains, or runs the CLI in subprocesses


def test_a_file_read_back_with_a_problem_never_replaces_the_target(tmp_path: Path) -> None:
    target = tmp_path / "v.mp4"
    target.write_bytes(b"earlier")
    with files.temporary_beside(target) as temporary:
        temporary.write_bytes(b"half a video")
        with pytest.raises(OutputError, match=r"cannot write .*v\.mp4: it holds 3 of 9 frames; the earlier file"):
            files.commit(temporary, target, lambda _: "it holds 3 of 9 frames")
    assert target.read_bytes() == b"earlier" and partials(tmp_path) == []


def test_a_video_on_a_nearly_full_disk_is_one_line_and_the_earlier_video_stays(tmp_path: Path) -> None:
    """A 400 KiB tmpfs with a good video on it, then filled to 24 KiB short of full: the next, longer video
    does not fit, OpenCV's writer says nothing, and the command says the disk is full, exits 2 and leaves
    the good video whole, with no temporary file beside it."""
    folder = tmp_path / "full"
    folder.mkdir()
    video = folder / "v.mp4"
    play = ["play", "tracker", "vs", "random", "--video", video]
    script = f"""
mount -t tmpfs -o size=400k tmpfs {folder} || exit 99
{cli(*play, "--points", "1")} > /dev/null 2>&1 || exit 98
sha256sum {video} > {folder}/../before
head -c 1000000 /dev/zero > {folder}/filler 2>/dev/null
truncate -s -24K {folder}/filler
{cli(*play, "--points", "3", "--overwrite")} > /dev/null
echo "rc=$?" >&2
ls -a {folder} >&2
sha256sum --check --quiet {folder}/../before >&2 && echo "unchanged" >&2
"""
    completed = in_mount_namespace(script)
    if completed.returncode == 99:
        pytest.skip(f"cannot mount a tmpfs here: {completed.stderr.strip()}")
    assert completed.returncode == 0, completed.stderr
    lines = completed.stderr.splitlines()
    rc = next(index for index, line in enumerate(lines) if line.startswith("rc="))
    assert lines[rc] == "rc=2", completed.stderr
    refused_process(replace_stderr(completed, "\n".join(lines[:rc]) + "\n"), f"disk full writing {video}")
    assert sorted(lines[rc + 1 : -1]) == [".", "..", "filler", "v.mp4"] and lines[-1] == "unchanged", completed.stderr
