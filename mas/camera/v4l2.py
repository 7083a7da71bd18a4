"""A real camera through OpenCV's V4L2 backend (Linux UVC webcams and the like).

Order matters to V4L2 drivers: FOURCC first, then width and height, then a one-buffer queue
(``CAP_PROP_BUFFERSIZE = 1``: the driver keeps no backlog of stale frames). Exposure is
``CAP_PROP_AUTO_EXPOSURE`` (1 = manual, 3 = auto, OpenCV's V4L2 mapping) and
``CAP_PROP_EXPOSURE``; manual exposure keeps the laser's brightness from being "corrected"
away. Every value is read back, logged, and a warning is logged when the driver chose
something else. A missing, forbidden or busy device raises :class:`CameraOpenError` naming the
device and the fix.
"""

from __future__ import annotations

import errno
import os
import stat
import time
from collections.abc import Callable
from typing import Any, Literal

import structlog

from mas.camera.frames import Channel
from mas.camera.source import CameraError, CameraOpenError, FrameSource, RawFrame

log = structlog.get_logger(__name__)

AUTO_EXPOSURE_MANUAL = 1.0  # OpenCV V4L2: V4L2_EXPOSURE_MANUAL
AUTO_EXPOSURE_AUTO = 3.0  # V4L2_EXPOSURE_APERTURE_PRIORITY, what UVC cameras call "auto"
FAIL_PAUSE_S = 0.02  # after a failed read, so an unplugged camera does not spin a core


def device_path(device: str | int) -> str:
    """``/dev/videoN`` for an index (int or digits); paths are returned unchanged."""
    if isinstance(device, int) or str(device).isdigit():
        return f"/dev/video{int(device)}"
    return str(device)


def explain_open_error(path: str, err: OSError) -> str:
    """The user-facing message for an OSError from opening the device node."""
    code = err.errno
    if code in (errno.EACCES, errno.EPERM):
        return (
            f"camera {path}: permission denied. Fix: add the user to the 'video' group "
            "(`sudo usermod -aG video $USER`, then log in again), or install the udev rule from "
            "deploy/; the systemd unit gets it with SupplementaryGroups=video"
        )
    if code == errno.EBUSY:
        return (
            f"camera {path}: device busy: another process has it open. Fix: find it with "
            f"`fuser {path}` and stop it"
        )
    if code in (errno.ENOENT, errno.ENODEV, errno.ENXIO):
        return (
            f"camera {path}: no such device (unplugged?). Fix: check the cable; list cameras "
            "with `v4l2-ctl --list-devices` and set camera.device"
        )
    return f"camera {path}: cannot open ({os.strerror(code or 0)}). Fix: check the device"


def check_device_node(path: str) -> None:
    """Raise CameraOpenError unless ``path`` is a video device node this process may open."""
    try:
        st = os.stat(path)
    except OSError as e:
        raise CameraOpenError(explain_open_error(path, e)) from None
    if not stat.S_ISCHR(st.st_mode):
        raise CameraOpenError(
            f"camera {path}: not a video4linux device (not a character device). Fix: set "
            'camera.device to /dev/videoN, or backend = "file" to replay a recording'
        )
    try:
        fd = os.open(path, os.O_RDWR | os.O_NONBLOCK)
    except OSError as e:
        raise CameraOpenError(explain_open_error(path, e)) from None
    os.close(fd)


def fourcc_text(code: float) -> str:
    value = int(code)
    return "".join(chr((value >> (8 * i)) & 0xFF) for i in range(4)) if value > 0 else ""


class V4L2Source(FrameSource):
    def __init__(
        self,
        device: str | int = "/dev/video0",
        *,
        fourcc: str = "MJPG",
        width_px: int = 320,
        height_px: int = 240,
        fps: float = 30.0,
        exposure: Literal["auto", "manual"] = "auto",
        exposure_value: float = 100.0,
        channel: Channel = "red",
        stall_timeout_s: float = 0.3,
        first_frame_timeout_s: float = 3.0,
        clock: Callable[[], float] = time.monotonic,
        capture_factory: Callable[[str, int], Any] | None = None,
    ) -> None:
        super().__init__(
            channel=channel,
            stall_timeout_s=stall_timeout_s,
            first_frame_timeout_s=first_frame_timeout_s,
            clock=clock,
        )
        self.path = device_path(device)
        self.name = self.path
        self.fourcc = fourcc
        self.width_px, self.height_px, self.fps = width_px, height_px, fps
        self.exposure, self.exposure_value = exposure, exposure_value
        self.accepted: dict[str, float | str] = {}
        self._factory = capture_factory
        self._cap: Any = None
        self._first: RawFrame | None = None
        self._failing_since: float | None = None

    def _open(self) -> None:
        check_device_node(self.path)
        import cv2  # lazy: the operator station never needs OpenCV

        factory = self._factory or cv2.VideoCapture
        cap = factory(self.path, cv2.CAP_V4L2)
        if not cap.isOpened():
            cap.release()
            raise CameraOpenError(
                f"camera {self.path}: the V4L2 driver refused it: device busy (another process "
                f"has it open; find it with `fuser {self.path}`) or not a capture node (UVC "
                "cameras also create a metadata node: try the neighbouring /dev/video*)"
            )
        requested: dict[str, float | str] = {
            "width_px": self.width_px,
            "height_px": self.height_px,
            "fps": self.fps,
            "buffer_frames": 1,
        }
        if self.fourcc:
            cap.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter.fourcc(*self.fourcc))
            requested["fourcc"] = self.fourcc
        cap.set(cv2.CAP_PROP_FRAME_WIDTH, self.width_px)
        cap.set(cv2.CAP_PROP_FRAME_HEIGHT, self.height_px)
        cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)
        cap.set(cv2.CAP_PROP_FPS, self.fps)
        if self.exposure == "manual":
            cap.set(cv2.CAP_PROP_AUTO_EXPOSURE, AUTO_EXPOSURE_MANUAL)
            cap.set(cv2.CAP_PROP_EXPOSURE, self.exposure_value)
            requested["auto_exposure"] = AUTO_EXPOSURE_MANUAL
            requested["exposure"] = self.exposure_value
        else:
            cap.set(cv2.CAP_PROP_AUTO_EXPOSURE, AUTO_EXPOSURE_AUTO)
            requested["auto_exposure"] = AUTO_EXPOSURE_AUTO
        self.accepted = {
            "fourcc": fourcc_text(cap.get(cv2.CAP_PROP_FOURCC)),
            "width_px": float(cap.get(cv2.CAP_PROP_FRAME_WIDTH)),
            "height_px": float(cap.get(cv2.CAP_PROP_FRAME_HEIGHT)),
            "fps": float(cap.get(cv2.CAP_PROP_FPS)),
            "buffer_frames": float(cap.get(cv2.CAP_PROP_BUFFERSIZE)),
            "auto_exposure": float(cap.get(cv2.CAP_PROP_AUTO_EXPOSURE)),
            "exposure": float(cap.get(cv2.CAP_PROP_EXPOSURE)),
        }
        log.info("camera.configured", camera=self.path, requested=requested, accepted=self.accepted)
        for key, want in requested.items():
            got = self.accepted.get(key)
            if isinstance(want, str) or isinstance(got, str):
                differs = str(got) != str(want)
            else:
                differs = got is None or abs(float(got) - float(want)) > 1e-3 * max(1.0, abs(want))
            if differs:
                log.warning(
                    "camera.setting_differs",
                    camera=self.path,
                    setting=key,
                    requested=want,
                    accepted=got,
                )
        ok, frame = cap.read()
        if not ok or frame is None:
            cap.release()
            raise CameraOpenError(
                f"camera {self.path}: opened but delivers no frames: device busy (another "
                f"process has it open; find it with `fuser {self.path}`) or {self.fourcc or 'the'}"
                f" {self.width_px}x{self.height_px} format unsupported (see `v4l2-ctl -d "
                f"{self.path} --list-formats-ext`)"
            )
        self._cap = cap
        self._first = frame

    def _release(self) -> None:
        if self._cap is not None:
            self._cap.release()
            self._cap = None

    def _grab(self) -> RawFrame | None:
        if self._first is not None:
            first, self._first = self._first, None
            return first
        ok, frame = self._cap.read()
        if ok and frame is not None:
            self._failing_since = None
            image: RawFrame = frame
            return image
        now = self.clock()
        if self._failing_since is None:
            self._failing_since = now
        elif now - self._failing_since > max(2.0, 10 * self.stall_timeout_s):
            raise CameraError(
                f"camera {self.path}: no frames for {now - self._failing_since:.1f} s (unplugged "
                "or taken by another process); check the cable and restart the MAS"
            )
        self._stop.wait(FAIL_PAUSE_S)
        return None
