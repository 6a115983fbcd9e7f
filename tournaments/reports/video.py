"""MP4 recording of games with OpenCV (``arena play --video``), written atomically: OpenCV writes into a
temporary file beside the target (:func:`arena.core.files.temporary_beside`), which replaces the target only
when the recording is closed whole; an interrupted or failed recording leaves the target as it was."""

from __future__ import annotations

from contextlib import ExitStack
from pathlib import Path

import cv2
import numpy as np

from arena.core.errors import UserError
from arena.core.files import check_replaceable, commit, temporary_beside


class VideoRecorder:
    """Appends RGB frames to an MP4 file (codec ``mp4v``); use as a callable and :meth:`close` it (or
    :meth:`discard` it), or as a context manager, which keeps the video only if its block raised nothing.
    Frames are scaled up by ``scale`` so the 210×160 Atari picture is watchable."""

    def __init__(self, path: str | Path, fps: float = 15.0, scale: int = 3) -> None:
        self.path, self.fps, self.scale = Path(path), fps, scale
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
        """Finish the video and put it in place (nothing is written if no frame came)."""
        if self._writer is not None:
            self._writer.release()
            self._writer = None
            if self._temporary is not None:
                commit(self._temporary, self.path)
        self._cleanup.close()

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
