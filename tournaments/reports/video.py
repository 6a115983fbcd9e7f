"""MP4 recording of games with OpenCV (``arena play --video``)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from arena.core.errors import UserError


class VideoRecorder:
    """Appends RGB frames to an MP4 file (codec ``mp4v``); use as a callable and close it, or as a
    context manager. Frames are scaled up by ``scale`` so the 210×160 Atari picture is watchable."""

    def __init__(self, path: str | Path, fps: float = 15.0, scale: int = 3) -> None:
        self.path, self.fps, self.scale = Path(path), fps, scale
        self._writer: cv2.VideoWriter | None = None
        self.frames = 0

    def __call__(self, frame: np.ndarray) -> None:
        height, width = frame.shape[0] * self.scale, frame.shape[1] * self.scale
        if self._writer is None:
            self._writer = cv2.VideoWriter(str(self.path), cv2.VideoWriter_fourcc(*"mp4v"), self.fps, (width, height))
            if not self._writer.isOpened():
                raise UserError(f"cannot write video {self.path}")
        big = cv2.resize(frame, (width, height), interpolation=cv2.INTER_NEAREST)
        self._writer.write(cv2.cvtColor(big, cv2.COLOR_RGB2BGR))
        self.frames += 1

    def close(self) -> None:
        if self._writer is not None:
            self._writer.release()
            self._writer = None

    def __enter__(self) -> VideoRecorder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
