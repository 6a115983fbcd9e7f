"""MP4 recording of games with OpenCV (``arena play --video``, ``arena replay --video``), written atomically:
OpenCV writes into a temporary file beside the target (:func:`arena.core.files.temporary_beside`), which
replaces the target only when the recording is closed and read back whole (its container opens and holds
every frame written: OpenCV's writer ignores write errors, so a full disk shows only there); an interrupted or
failed recording, a full disk included, leaves the target as it was."""

from __future__ import annotations

import os
from contextlib import ExitStack
from pathlib import Path

import cv2
import numpy as np

from arena.core.errors import UserError
from arena.core.files import check_replaceable, commit, temporary_beside

FFMPEG_QUIET = -8  # FFmpeg's AV_LOG_QUIET


class VideoRecorder:
    """Appends RGB frames to an MP4 file (codec ``mp4v``); use as a callable and :meth:`close` it (or
    :meth:`discard` it), or as a context manager, which keeps the video only if its block raised nothing.
    Frames are scaled up by ``scale`` so the 210×160 Atari picture is watchable."""

    def __init__(self, path: str | Path, fps: float = 15.0, scale: int = 3) -> None:
        self.path, self.fps, self.scale = Path(path), fps, scale
        # FFmpeg's own log would print "moov atom not found" as an incomplete file is read back; the error
        # of close() says what is wrong. OpenCV reads the level when it first uses FFmpeg: before the writer.
        os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", str(FFMPEG_QUIET))
        check_replaceable(self.path)
        self._writer: cv2.VideoWriter | None = None
        self._temporary: Path | None = None
        self._cleanup = ExitStack()
        self.frames = 0

    def __call__(self, frame: np.ndarray) -> None:
        height, width = frame.shape[0] * self.scale, frame.shape[1] * self.scale
        if self._writer is None:
            self._temporary = self._cleanup.enter_context(temporary_beside(self.path))
            fourcc = cv2.VideoWriter_fourcc(*"mp4v")
            self._writer = cv2.VideoWriter(str(self._temporary), fourcc, self.fps, (width, height))
            if not self._writer.isOpened():
                self.discard()
                raise UserError(f"cannot write video {self.path}")
        big = cv2.resize(frame, (width, height), interpolation=cv2.INTER_NEAREST)
        self._writer.write(cv2.cvtColor(big, cv2.COLOR_RGB2BGR))
        self.frames += 1

    def close(self) -> None:
        """Finish the video and put it in place once it is read back whole (nothing is written if no frame
        came): OpenCV's writer ignores write errors, so a full disk shows only in the file it leaves."""
        try:
            if self._writer is not None:
                self._writer.release()
                self._writer = None
                if self._temporary is not None:
                    commit(self._temporary, self.path, self._problem)
        finally:
            self._cleanup.close()

    def _problem(self, written: Path) -> str | None:
        """What is wrong with the finished file ``written``, read back with OpenCV, or None if it is whole: a
        container that cannot be opened (not finalised: no index of its frames), or one that holds fewer
        frames than were written."""
        capture = cv2.VideoCapture(str(written))
        try:
            if not capture.isOpened():
                return "the video file is incomplete (its container was not finalised)"
            frames = int(capture.get(cv2.CAP_PROP_FRAME_COUNT))
        finally:
            capture.release()
        return None if frames == self.frames else f"the video file holds {frames} of its {self.frames} frames"

    def discard(self) -> None:
        """Drop the recording: the temporary file goes, the target stays as it was."""
        if self._writer is not None:
            self._writer.release()
            self._writer = None
        self._cleanup.close()

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(self, kind: type[BaseException] | None, *_exc: object) -> None:
        if kind is None:
            self.close()
        else:
            self.discard()
