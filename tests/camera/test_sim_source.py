"""The capture thread, newest-frame semantics and stall detection, driven by the sim source."""

import threading
import time
from collections.abc import Callable

import numpy as np
import pytest

from mas.camera import CameraConfig, CameraError, CameraStalled, CameraState, open_camera
from mas.camera.sim import SimSource

WAIT_S = 5.0  # generous: tests wait for conditions, they never assert on timing


def _eventually(predicate: Callable[[], bool], timeout_s: float = WAIT_S) -> bool:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.005)
    return predicate()


class Counter:
    """A renderer whose frames carry their render count in every pixel (mod 256)."""

    def __init__(self, shape: tuple[int, int] = (24, 32)) -> None:
        self.n = 0
        self.shape = shape
        self.stalled = threading.Event()
        self.fail = threading.Event()

    def __call__(self, now):
        if self.fail.is_set():
            raise RuntimeError("renderer exploded")
        if self.stalled.is_set():
            return None
        self.n += 1
        return np.full(self.shape, self.n % 256, np.uint8)


def test_frames_flow_and_sequence_numbers_increase():
    """After start, frames arrive with increasing seq and capture timestamps."""
    render = Counter()
    with SimSource(render, fps=200.0) as cam:
        first = cam.wait_for(0, WAIT_S)
        assert first is not None
        second = cam.wait_for(first.seq, WAIT_S)
        assert second is not None
        assert second.seq > first.seq and second.t_capture_s >= first.t_capture_s
        assert second.image.shape == (24, 32) and second.image.dtype == np.uint8
        assert cam.state() in (CameraState.STREAMING, CameraState.STALLED)
    assert cam.state() is CameraState.CLOSED


def test_latest_is_the_newest_frame():
    """A slow consumer gets the most recent frame, not a backlog."""
    render = Counter()
    cam = SimSource(render, fps=500.0)
    cam.start()
    try:
        assert _eventually(lambda: render.n >= 20)
        render.stalled.set()  # freeze the producer, then compare
        time.sleep(0.05)
        frame = cam.latest()
        assert frame is not None
        assert frame.seq == render.n
        assert int(frame.image[0, 0]) == render.n % 256
    finally:
        cam.close()


def test_stall_is_detected_and_clears_when_frames_resume():
    """A renderer returning None makes the source STALLED; new frames make it STREAMING."""
    render = Counter()
    cam = SimSource(render, fps=200.0, stall_timeout_s=0.05)
    cam.start()
    try:
        assert cam.wait_for(0, WAIT_S) is not None
        render.stalled.set()
        assert _eventually(lambda: cam.state() is CameraState.STALLED)
        health = cam.health()
        assert health.misses > 0 and health.age_s is not None and health.age_s > 0.05
        render.stalled.clear()
        assert _eventually(lambda: cam.state() is CameraState.STREAMING)
    finally:
        cam.close()


def test_stall_threshold_evaluated_at_a_given_time():
    """state(now) is STREAMING up to stall_timeout_s after the last frame and STALLED after."""
    cam = SimSource(Counter(), stall_timeout_s=0.2)
    frame = cam.step(10.0)
    assert frame is not None and frame.t_capture_s == 10.0
    assert cam.state(10.19) is CameraState.STREAMING
    assert cam.state(10.21) is CameraState.STALLED


def test_no_first_frame_is_starting_then_stalled():
    """A source that never delivers is STARTING until first_frame_timeout_s, then STALLED."""
    render = Counter()
    render.stalled.set()
    cam = SimSource(render, first_frame_timeout_s=1.0)
    assert cam.state() is CameraState.IDLE
    assert cam.step(100.0) is None
    assert cam.state(100.5) is CameraState.STARTING
    assert cam.state(101.5) is CameraState.STALLED


def test_virtual_time_steps_with_injected_stall():
    """In virtual time each step is one frame at the simulated now; a None render is a stall."""
    render = Counter()
    cam = SimSource(render, stall_timeout_s=0.25)
    seqs = []
    for k in range(10):
        now = k * 0.1
        if k == 4:
            render.stalled.set()
        frame = cam.step(now)
        seqs.append(None if frame is None else frame.seq)
    assert seqs[:4] == [1, 2, 3, 4] and all(s is None for s in seqs[4:])
    assert cam.state(0.5) is CameraState.STREAMING  # 0.2 s after the last frame at 0.3
    assert cam.state(0.9) is CameraState.STALLED


def test_renderer_failure_is_a_fault_without_restart():
    """An exception in capture ends it: FAILED with the message, and no new frames after."""
    render = Counter()
    cam = SimSource(render, fps=200.0)
    cam.start()
    try:
        assert cam.wait_for(0, WAIT_S) is not None
        render.fail.set()
        assert _eventually(lambda: cam.state() is CameraState.FAILED)
        latest = cam.latest()
        assert latest is not None
        render.fail.clear()
        time.sleep(0.05)
        assert cam.latest() is latest and cam.state() is CameraState.FAILED
        assert "renderer exploded" in (cam.health().last_error or "")
    finally:
        cam.close()


def test_colour_render_converted_with_the_configured_channel():
    """BGR frames from the renderer become grey with the chosen channel."""
    bgr = np.zeros((8, 8, 3), np.uint8)
    bgr[..., 2] = 180
    cam = SimSource(lambda now: bgr, channel="red")
    frame = cam.step(0.0)
    assert frame is not None and (frame.image == 180).all()


def test_bad_render_output_is_a_failure():
    """A renderer returning a non-image array fails the source with a clear error."""
    cam = SimSource(lambda now: np.zeros(0))
    assert cam.step(0.0) is None
    assert cam.state(0.0) is CameraState.FAILED
    assert "not an image" in (cam.health().last_error or "")


def test_closed_source_cannot_restart():
    """After close(), start() and step() raise instead of reopening."""
    cam = SimSource(Counter())
    cam.close()
    with pytest.raises(CameraError):
        cam.start()
    with pytest.raises(CameraError):
        cam.step(0.0)


def test_registry_builds_the_sim_backend():
    """open_camera builds a SimSource from [camera] and refuses sim without a renderer."""
    cfg = CameraConfig(backend="sim", fps=50.0, stall_timeout_s=0.4, channel="grey")
    cam = open_camera(cfg, render=Counter())
    assert isinstance(cam, SimSource) and cam.stall_timeout_s == 0.4 and cam.period_s == 0.02
    with pytest.raises(CameraError, match="renderer"):
        open_camera(cfg)


def test_fresh_raises_camera_stalled_when_not_streaming():
    """fresh() returns the newest frame while streaming and raises CameraStalled otherwise."""
    render = Counter()
    cam = SimSource(render, stall_timeout_s=0.2, first_frame_timeout_s=1.0)
    cam.step(0.0)
    assert cam.fresh(0.1).seq == 1
    with pytest.raises(CameraStalled, match="stalled") as e:
        cam.fresh(0.5)
    assert e.value.state is CameraState.STALLED
    idle = SimSource(render)
    with pytest.raises(CameraStalled, match="no frame yet"):
        idle.fresh()
