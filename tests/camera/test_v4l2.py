"""The V4L2 backend: named errors for missing, forbidden and busy devices; settings read back."""

import errno
import os
import subprocess
import sys
import time

import numpy as np
import pytest
from structlog.testing import capture_logs

from mas.camera import CameraConfig, CameraOpenError, CameraState, open_camera
from mas.camera.v4l2 import V4L2Source, device_path, explain_open_error, fourcc_text

CV_FOURCC = 6
CV_WIDTH, CV_HEIGHT, CV_FPS, CV_BUFFERSIZE = 3, 4, 5, 38
CV_AUTO_EXPOSURE, CV_EXPOSURE = 21, 15


def _code(text: str) -> int:
    return sum(ord(c) << (8 * i) for i, c in enumerate(text))


class FakeCapture:
    """Behaves like cv2.VideoCapture on a V4L2 device: it clamps what the 'driver' cannot do."""

    def __init__(
        self,
        *,
        opened: bool = True,
        delivers: bool = True,
        max_size: tuple[int, int] = (640, 480),
        formats: tuple[str, ...] = ("MJPG",),
    ) -> None:
        self.opened, self.delivers = opened, delivers
        self.max_size, self.formats = max_size, formats
        self.props = {
            CV_FOURCC: _code("YUYV"),
            CV_WIDTH: 640,
            CV_HEIGHT: 480,
            CV_FPS: 30.0,
            CV_BUFFERSIZE: 4,
            CV_AUTO_EXPOSURE: 3.0,
            CV_EXPOSURE: 156.0,
        }
        self.calls: list[tuple[str, object, object]] = []
        self.released = False
        self.reads = 0

    def __call__(self, path, api):
        self.calls.append(("open", path, api))
        return self

    def isOpened(self):
        return self.opened

    def set(self, prop, value):
        self.calls.append(("set", prop, value))
        if prop == CV_FOURCC and fourcc_text(value) not in self.formats:
            return False
        if prop == CV_WIDTH:
            value = min(value, self.max_size[0])
        if prop == CV_HEIGHT:
            value = min(value, self.max_size[1])
        self.props[prop] = value
        return True

    def get(self, prop):
        return float(self.props.get(prop, 0.0))

    def read(self):
        self.reads += 1
        if not self.delivers:
            return False, None
        w, h = int(self.props[CV_WIDTH]), int(self.props[CV_HEIGHT])
        frame = np.zeros((h, w, 3), np.uint8)
        frame[..., 2] = 200
        return True, frame

    def release(self):
        self.released = True


def test_missing_device_names_it():
    """A /dev/videoN that does not exist gives 'no such device' with the path and the fix."""
    with pytest.raises(CameraOpenError, match=r"/dev/video99: no such device.*v4l2-ctl"):
        V4L2Source("/dev/video99").start()


def test_index_maps_to_device_path():
    """A numeric device is /dev/videoN."""
    assert device_path(3) == "/dev/video3" and device_path("7") == "/dev/video7"
    assert device_path("/dev/v4l/by-id/cam") == "/dev/v4l/by-id/cam"


def test_regular_file_is_not_a_video_device(tmp_path):
    """A path that is not a character device is refused before OpenCV is involved."""
    f = tmp_path / "video0"
    f.write_text("x")
    with pytest.raises(CameraOpenError, match="not a video4linux device"):
        V4L2Source(str(f)).start()


@pytest.mark.parametrize(
    ("code", "words"),
    [
        (errno.EACCES, "'video' group"),
        (errno.EPERM, "udev rule"),
        (errno.EBUSY, "fuser /dev/video0"),
        (errno.ENODEV, "unplugged"),
        (errno.EIO, "cannot open"),
    ],
)
def test_open_errors_are_explained(code, words):
    """Each errno from opening the node maps to a message naming the device and the fix."""
    msg = explain_open_error("/dev/video0", OSError(code, os.strerror(code)))
    assert "/dev/video0" in msg and words in msg


def test_driver_refusal_is_reported_as_busy():
    """When the V4L2 driver will not open the node the message says busy and how to find who."""
    fake = FakeCapture(opened=False)
    with pytest.raises(CameraOpenError, match=r"busy.*fuser /dev/null"):
        V4L2Source("/dev/null", capture_factory=fake).start()
    assert fake.released


def test_no_frames_after_open_is_reported():
    """An open device that delivers nothing (busy stream, unsupported format) is an error."""
    fake = FakeCapture(delivers=False)
    with pytest.raises(CameraOpenError, match="delivers no frames"):
        V4L2Source("/dev/null", capture_factory=fake).start()
    assert fake.released


def test_settings_order_and_read_back():
    """FOURCC is set before the size, then a one-frame buffer; differences are logged."""
    fake = FakeCapture(max_size=(320, 240))
    cam = V4L2Source(
        "/dev/null",
        width_px=640,
        height_px=480,
        capture_factory=fake,
        exposure="manual",
        exposure_value=50.0,
    )
    with capture_logs() as logs:
        cam.start()
    try:
        props = [c[1] for c in fake.calls if c[0] == "set"]
        assert props.index(CV_FOURCC) < props.index(CV_WIDTH) < props.index(CV_BUFFERSIZE)
        assert fake.props[CV_AUTO_EXPOSURE] == 1.0 and fake.props[CV_EXPOSURE] == 50.0
        assert cam.accepted["width_px"] == 320.0 and cam.accepted["fourcc"] == "MJPG"
        differs = {e["setting"] for e in logs if e["event"] == "camera.setting_differs"}
        assert {"width_px", "height_px"} <= differs and "fourcc" not in differs
        configured = [e for e in logs if e["event"] == "camera.configured"]
        assert configured and configured[0]["accepted"]["width_px"] == 320.0
        frame = cam.wait_for(0, 5.0)
        assert frame is not None and frame.image.shape == (240, 320)
        assert (frame.image == 200).all()  # red channel by default
    finally:
        cam.close()
    assert fake.released


def test_lost_camera_stalls_then_fails():
    """When reads stop succeeding the source stalls, then fails instead of spinning forever."""
    fake = FakeCapture()
    clock = {"t": 0.0}
    cam = V4L2Source(
        "/dev/null", capture_factory=fake, stall_timeout_s=0.05, clock=lambda: clock["t"]
    )
    cam.start()
    try:
        assert cam.wait_for(0, 5.0) is not None
        fake.delivers = False
        reads = fake.reads
        deadline = time.monotonic() + 5.0
        while fake.reads < reads + 2 and time.monotonic() < deadline:
            time.sleep(0.005)  # failing reads have happened, all stamped t = 0
        clock["t"] = 1.0
        assert cam.state() is CameraState.STALLED
        clock["t"] = 10.0
        while cam.state() is not CameraState.FAILED and time.monotonic() < deadline:
            time.sleep(0.005)
        assert cam.state() is CameraState.FAILED
        assert "no frames" in (cam.health().last_error or "")
    finally:
        cam.close()


def test_registry_does_not_import_opencv_until_started():
    """Building the v4l2 source loads no OpenCV; only opening the device does."""
    code = (
        "import sys\n"
        "from mas.camera import CameraConfig, open_camera\n"
        "open_camera(CameraConfig(backend='v4l2', device='/dev/video99'))\n"
        "print('cv2' in sys.modules)\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"


@pytest.mark.hardware
@pytest.mark.skipif(not os.path.exists("/dev/video0"), reason="no /dev/video0 on this machine")
def test_real_camera_streams():
    """A real camera at /dev/video0 delivers grey frames of the configured size."""
    cam = open_camera(CameraConfig(device="/dev/video0"))
    cam.start()
    try:
        frame = cam.wait_for(0, 5.0)
        assert frame is not None and frame.image.ndim == 2
        assert cam.state() is CameraState.STREAMING
    finally:
        cam.close()
