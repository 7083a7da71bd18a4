"""Recorded replay: frames from a video file through the same capture path as a camera."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from mas.camera.frames import Channel
from mas.camera.source import CameraOpenError, FrameSource, RawFrame


class VideoFileSource(FrameSource):
    """Plays ``path`` paced at the file's frame rate (``realtime``) or as fast as it decodes.

    At the end it reports ENDED, or starts again when ``loop`` is set.
    """

    def __init__(
        self,
        path: str | Path,
        *,
        loop: bool = False,
        realtime: bool = True,
        fps: float | None = None,
        channel: Channel = "grey",
        stall_timeout_s: float = 0.3,
        first_frame_timeout_s: float = 3.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        super().__init__(
            channel=channel,
            stall_timeout_s=stall_timeout_s,
            first_frame_timeout_s=first_frame_timeout_s,
            clock=clock,
        )
        self.path = Path(path)
        self.name = f"file:{self.path.name}"
        self.loop = loop
        self.realtime = realtime
        self._fps_override = fps
        self.fps = 0.0
        self.frame_count = 0
        self._cap: Any = None
        self._next_t: float | None = None

    def _open(self) -> None:
        if not self.path.is_file():
            raise CameraOpenError(
                f"video file {self.path}: not found; check camera.device (the file backend "
                "reads the path given there)"
            )
        import cv2  # lazy: only the camera backends need OpenCV

        cap = cv2.VideoCapture(str(self.path))
        if not cap.isOpened():
            raise CameraOpenError(
                f"video file {self.path}: cannot be decoded (not a video, or a codec OpenCV "
                "lacks); re-encode it, e.g. `ffmpeg -i IN -c:v mjpeg -q:v 2 OUT.avi`"
            )
        file_fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self.fps = self._fps_override or (file_fps if 0 < file_fps < 1000 else 30.0)
        self.frame_count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        self._cap = cap

    def _release(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None

    def _grab(self) -> RawFrame | None:
        import cv2

        if self.realtime and self._step_now is None:
            now = self.clock()
            if self._next_t is None:
                self._next_t = now
            delay = self._next_t - now
            if delay > 0 and self._stop.wait(delay):
                return None
            self._next_t = max(self._next_t + 1.0 / self.fps, self.clock() - 1.0 / self.fps)
        ok, frame = self._cap.read()
        if not ok and self.loop:
            self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
            ok, frame = self._cap.read()
        if not ok:
            self._ended = True
            return None
        image: RawFrame = frame
        return image
