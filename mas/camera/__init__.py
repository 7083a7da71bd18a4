"""Camera drivers: one interface (:class:`FrameSource`), backends chosen by ``[camera] backend``.

``v4l2`` is a real camera, ``file`` replays a recording through the same path, ``sim`` wraps
the simulator's renderer. Backends are imported only when chosen, and only the real ones load
OpenCV, so the operator station and the pure core never need it.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable
from typing import Any

from mas.camera.config import CameraConfig
from mas.camera.frames import Frame, to_grey
from mas.camera.source import (
    CameraError,
    CameraHealth,
    CameraOpenError,
    CameraStalled,
    CameraState,
    FrameSource,
    RawFrame,
)

BACKENDS: dict[str, tuple[str, str]] = {
    "v4l2": ("mas.camera.v4l2", "V4L2Source"),
    "file": ("mas.camera.video_file", "VideoFileSource"),
    "sim": ("mas.camera.sim", "SimSource"),
}


def open_camera(
    cfg: CameraConfig,
    *,
    render: Callable[[float], RawFrame | None] | None = None,
    clock: Callable[[], float] = time.monotonic,
) -> FrameSource:
    """Build (not start) the source ``cfg.backend`` names. ``render`` is required for ``sim``."""
    if cfg.backend not in BACKENDS:
        raise CameraError(
            f"camera.backend: unknown backend {cfg.backend!r}; use {', '.join(BACKENDS)}"
        )
    module_name, class_name = BACKENDS[cfg.backend]
    cls: Any = getattr(importlib.import_module(module_name), class_name)
    common: dict[str, Any] = {
        "channel": cfg.channel,
        "stall_timeout_s": cfg.stall_timeout_s,
        "first_frame_timeout_s": cfg.first_frame_timeout_s,
        "clock": clock,
    }
    if cfg.backend == "sim":
        if render is None:
            raise CameraError(
                "camera.backend = 'sim' needs the simulator's renderer (mas run --sim)"
            )
        source: FrameSource = cls(render, fps=cfg.fps, **common)
    elif cfg.backend == "file":
        source = cls(cfg.device, loop=cfg.loop, realtime=cfg.realtime, **common)
    else:
        source = cls(
            cfg.device,
            fourcc=cfg.fourcc,
            width_px=cfg.width_px,
            height_px=cfg.height_px,
            fps=cfg.fps,
            exposure=cfg.exposure,
            exposure_value=cfg.exposure_value,
            **common,
        )
    return source


__all__ = [
    "BACKENDS",
    "CameraConfig",
    "CameraError",
    "CameraHealth",
    "CameraOpenError",
    "CameraStalled",
    "CameraState",
    "Frame",
    "FrameSource",
    "open_camera",
    "to_grey",
]
