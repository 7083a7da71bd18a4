"""Frames from the simulator's renderer behind the camera interface.

The renderer is any callable ``render(now) -> image | None``; returning None is a camera stall
(the simulator injects ``camera_stall`` faults that way), and the same stall detection as on
the robot turns it into :attr:`CameraState.STALLED`. In real time (loopback mode) a thread
calls it at ``fps``; in virtual time the runner calls :meth:`FrameSource.step` with its ``now``.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from mas.camera.frames import Channel
from mas.camera.source import FrameSource, RawFrame

Renderer = Callable[[float], RawFrame | None]


class SimSource(FrameSource):
    name = "sim"

    def __init__(
        self,
        render: Renderer,
        *,
        fps: float = 30.0,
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
        if fps <= 0:
            raise ValueError("fps must be positive")
        self.render = render
        self.period_s = 1.0 / fps
        self._next_t: float | None = None

    def _open(self) -> None:
        pass

    def _release(self) -> None:
        pass

    def _grab(self) -> RawFrame | None:
        if self._step_now is not None:  # virtual time: no pacing
            return _checked(self.render(self._step_now))
        now = self.clock()
        if self._next_t is None:
            self._next_t = now
        delay = self._next_t - now
        if delay > 0 and self._stop.wait(delay):
            return None
        self._next_t = max(self._next_t + self.period_s, self.clock() - self.period_s)
        return _checked(self.render(self.clock()))


def _checked(image: RawFrame | None) -> RawFrame | None:
    if image is None:
        return None
    arr = np.asarray(image)
    if arr.ndim not in (2, 3) or arr.size == 0:
        raise ValueError(f"sim renderer returned an array of shape {arr.shape}, not an image")
    return arr
