"""Recorded replay: a small video written with cv2.VideoWriter plays through the same path."""

import itertools
import time
from collections.abc import Callable

import cv2
import numpy as np
import pytest

from mas.camera import CameraConfig, CameraOpenError, CameraState, Frame, open_camera
from mas.camera.video_file import VideoFileSource

FRAMES = 12
WAIT_S = 5.0


@pytest.fixture(scope="module")
def video(tmp_path_factory):
    """An MJPG AVI of FRAMES frames whose brightness encodes the frame index."""
    path = tmp_path_factory.mktemp("video") / "run.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), 25.0, (64, 48))
    assert writer.isOpened()
    for i in range(FRAMES):
        frame = np.full((48, 64, 3), 20 + 18 * i, np.uint8)
        writer.write(frame)
    writer.release()
    return path


def _drain(cam: VideoFileSource, until: Callable[[list[Frame]], bool]) -> list[Frame]:
    seen: list[Frame] = []
    deadline = time.monotonic() + WAIT_S
    last = 0
    while time.monotonic() < deadline and not until(seen):
        f = cam.wait_for(last, 0.2)
        if f is not None:
            seen.append(f)
            last = f.seq
        elif cam.state() is CameraState.ENDED:
            break
    return seen


def test_plays_every_frame_in_order_then_ends(video):
    """Stepping through the file yields its frames in order, then ENDED."""
    cam = VideoFileSource(video, realtime=False)
    levels = []
    for k in range(FRAMES + 2):
        f = cam.step(float(k))
        if f is not None:
            levels.append(int(np.median(f.image)))
    assert len(levels) == FRAMES
    np.testing.assert_allclose(levels, [20 + 18 * i for i in range(FRAMES)], atol=4)
    assert cam.state() is CameraState.ENDED
    assert cam.fps == pytest.approx(25.0) and cam.frame_count == FRAMES


def test_threaded_replay_reaches_the_end(video):
    """In a capture thread the file plays to its end and the source reports ENDED."""
    cam = VideoFileSource(video, realtime=True)
    cam.start()
    try:
        frames = _drain(cam, lambda seen: False)
        assert frames and frames[-1].seq <= FRAMES
        assert cam.state() is CameraState.ENDED
        assert all(b.seq > a.seq for a, b in itertools.pairwise(frames))
    finally:
        cam.close()


def test_loop_restarts_at_the_end(video):
    """With loop, replay continues past the last frame instead of ending."""
    cam = VideoFileSource(video, loop=True, realtime=False)
    cam.start()
    try:
        frames = _drain(cam, lambda seen: bool(seen) and seen[-1].seq > 2 * FRAMES)
        assert frames[-1].seq > 2 * FRAMES
        assert cam.state() is not CameraState.ENDED
    finally:
        cam.close()


def test_missing_and_undecodable_files(tmp_path):
    """A missing path and a non-video file give errors naming the file and the fix."""
    with pytest.raises(CameraOpenError, match="not found"):
        VideoFileSource(tmp_path / "nope.avi").start()
    junk = tmp_path / "junk.avi"
    junk.write_bytes(b"this is not a video" * 10)
    with pytest.raises(CameraOpenError, match="cannot be decoded"):
        VideoFileSource(junk).start()


def test_registry_builds_the_file_backend(video):
    """[camera] backend = "file" replays camera.device with the loop and pacing options."""
    cam = open_camera(CameraConfig(backend="file", device=str(video), loop=True, realtime=False))
    assert isinstance(cam, VideoFileSource) and cam.loop and not cam.realtime
    assert cam.step(0.0) is not None
    cam.close()
