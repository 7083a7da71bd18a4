"""The ``[camera]`` config section (pure: no OpenCV import)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal


@dataclass(frozen=True)
class CameraConfig:
    backend: Literal["v4l2", "file", "sim"] = field(
        default="v4l2",
        metadata={"help": "v4l2 = a real camera, file = recorded replay, sim = the simulator"},
    )
    device: str = field(
        default="/dev/video0",
        metadata={"help": "v4l2: /dev/videoN (or its index N); file: the video file's path"},
    )
    fourcc: str = field(
        default="MJPG",
        metadata={
            "help": "pixel format to request, 4 characters (MJPG, YUYV, GREY); '' = driver's"
        },
    )
    width_px: int = field(default=320, metadata={"gt": 0, "le": 8192})
    height_px: int = field(default=240, metadata={"gt": 0, "le": 8192})
    fps: float = field(
        default=30.0,
        metadata={"gt": 0, "le": 1000, "help": "frame rate to request (sim: frame rate rendered)"},
    )
    exposure: Literal["auto", "manual"] = field(
        default="auto",
        metadata={
            "help": "manual exposure keeps the laser's brightness steady; set exposure_value"
        },
    )
    exposure_value: float = field(
        default=100.0,
        metadata={"ge": 0, "help": "manual exposure in the driver's units (UVC: 100 us steps)"},
    )
    channel: Literal["grey", "red"] = field(
        default="red",
        metadata={
            "help": "colour frames: red = the red channel (best for a red laser), grey = luma"
        },
    )
    stall_timeout_s: float = field(
        default=0.3,
        metadata={"gt": 0, "le": 10, "help": "no new frame for this long = camera stalled"},
    )
    first_frame_timeout_s: float = field(
        default=3.0,
        metadata={"gt": 0, "le": 60, "help": "time allowed from start to the first frame"},
    )
    loop: bool = field(default=False, metadata={"help": "file backend: restart at the end"})
    realtime: bool = field(
        default=True,
        metadata={"help": "file backend: pace frames at the file's fps (false = as fast as read)"},
    )

    def __post_init__(self) -> None:
        if self.fourcc and (len(self.fourcc) != 4 or not self.fourcc.isascii()):
            raise ValueError(
                f"fourcc: expected 4 ASCII characters such as 'MJPG' or 'YUYV', got "
                f"{self.fourcc!r}; list the camera's formats with `v4l2-ctl --list-formats-ext`"
            )
        if not self.device:
            raise ValueError("device: must not be empty; set it to /dev/video0 or a video file")
