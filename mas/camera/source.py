"""The camera interface: a capture thread that keeps only the newest frame, with stall detection.

python-can's ``BusABC`` is the model: the shared behaviour lives here and a backend implements
three small hooks. ``read()`` on a real camera blocks for a frame period or longer, so capture
runs in its own thread; the consumer (the MAS perception loop) asks for :meth:`latest` whenever
it is ready and never waits on the driver. Frames it was too slow for are dropped, which is
what a control loop wants: the newest view of the terrain.

A source that delivers no new frame within ``stall_timeout_s`` reports
:attr:`CameraState.STALLED`; before its first frame it is ``STARTING`` until
``first_frame_timeout_s`` has passed, then ``STALLED``. The MAS treats anything but
``STREAMING`` as unknown terrain. A backend error ends capture with ``FAILED`` and the source
does not restart itself: the operator (or systemd) decides.

For virtual time the simulator calls :meth:`step` instead of :meth:`start`: one synchronous
grab stamped with the simulated ``now``, and the same state logic evaluated at that ``now``.
"""

from __future__ import annotations

import contextlib
import threading
import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from enum import Enum
from types import TracebackType

import numpy as np
import structlog
from numpy.typing import NDArray

from mas.camera.frames import Channel, Frame, to_grey

log = structlog.get_logger(__name__)


class CameraError(Exception):
    """A camera problem a user can fix; the message names the device and the likely fix."""


class CameraOpenError(CameraError):
    """The device or file could not be opened or configured."""


class CameraStalled(CameraError):  # noqa: N818 (the name the MAS and the brief use)
    """Raised by :meth:`FrameSource.fresh` when there is no fresh frame (any state but
    STREAMING); ``state`` says which. The MAS treats the terrain as unknown."""

    def __init__(self, message: str, state: CameraState) -> None:
        super().__init__(message)
        self.state = state


class CameraState(Enum):
    STARTING = "starting"  # started, first frame not yet due
    STREAMING = "streaming"  # a fresh frame is available
    STALLED = "stalled"  # no new frame within the timeout: terrain is unknown
    ENDED = "ended"  # a recording reached its end (no loop)
    FAILED = "failed"  # the backend raised; capture stopped
    CLOSED = "closed"
    IDLE = "idle"  # not started


@dataclass(frozen=True)
class CameraHealth:
    state: CameraState
    frames: int  # frames captured since start
    age_s: float | None  # age of the newest frame, None before the first
    misses: int  # reads that returned no frame
    last_error: str | None


RawFrame = NDArray[np.generic]


class FrameSource(ABC):
    """Base of every camera backend. Subclasses implement ``_open``, ``_grab`` and ``_release``.

    ``_grab`` blocks until the next frame (or its pacing time) and returns the raw image, or
    None when no frame came this time (a transient miss; stall detection covers persistent
    ones). It may set ``self._ended = True`` to report the end of a recording.
    """

    name = "camera"

    def __init__(
        self,
        *,
        channel: Channel = "grey",
        stall_timeout_s: float = 0.3,
        first_frame_timeout_s: float = 3.0,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        if stall_timeout_s <= 0 or first_frame_timeout_s <= 0:
            raise ValueError("stall_timeout_s and first_frame_timeout_s must be positive")
        self.channel: Channel = channel
        self.stall_timeout_s = stall_timeout_s
        self.first_frame_timeout_s = first_frame_timeout_s
        self.clock = clock
        self._lock = threading.Condition()
        self._latest: Frame | None = None
        self._seq = 0
        self._misses = 0
        self._t_start: float | None = None
        self._error: str | None = None
        self._ended = False
        self._closed = False
        self._opened = False
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._step_now: float | None = None  # the simulated time while step() grabs

    # ----- hooks -----

    @abstractmethod
    def _open(self) -> None:
        """Open and configure the device; raise CameraOpenError with the fix on failure."""

    @abstractmethod
    def _grab(self) -> RawFrame | None:
        """Block for the next raw frame; None if none came (transient)."""

    @abstractmethod
    def _release(self) -> None:
        """Release the device (called once, from close())."""

    # ----- lifecycle -----

    def start(self) -> None:
        """Open the device (errors surface here, in the caller's thread) and start capture."""
        if self._closed:
            raise CameraError(f"{self.name}: closed; create a new source to restart")
        if self._thread is not None:
            return
        self._ensure_open()
        self._t_start = self.clock()
        self._thread = threading.Thread(target=self._run, name=f"capture-{self.name}", daemon=True)
        self._thread.start()

    def step(self, now: float) -> Frame | None:
        """Synchronous capture for virtual time: one grab, stamped ``now``. No thread."""
        if self._thread is not None:
            raise CameraError(f"{self.name}: step() cannot be used while the capture thread runs")
        if self._closed:
            raise CameraError(f"{self.name}: closed")
        self._ensure_open()
        if self._t_start is None:
            self._t_start = now
        if self._error is not None or self._ended:
            return None
        self._step_now = now
        try:
            self._capture_once(lambda: now)
        finally:
            self._step_now = None
        with self._lock:
            frame = self._latest
        return frame if frame is not None and frame.t_capture_s == now else None

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        thread = self._thread
        stuck = False
        if thread is not None:
            thread.join(timeout=max(2.0, 3 * self.stall_timeout_s))
            # a driver read that never returns: releasing under it could crash the process
            stuck = thread.is_alive()
            if stuck:
                log.warning("camera.close_timeout", camera=self.name)
        if self._opened and not stuck:
            try:
                self._release()
            except Exception as e:  # releasing must never raise into shutdown
                log.warning("camera.release_failed", camera=self.name, error=str(e))
        with self._lock:
            self._lock.notify_all()

    def __enter__(self) -> FrameSource:
        self.start()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()

    # ----- consumer side -----

    def latest(self) -> Frame | None:
        """The newest frame, or None before the first. Never blocks on the device."""
        with self._lock:
            return self._latest

    def fresh(self, now: float | None = None) -> Frame:
        """The newest frame if the source is STREAMING, else raise :class:`CameraStalled`."""
        health = self.health(now)
        frame = self.latest()
        if health.state is not CameraState.STREAMING or frame is None:
            age = (
                "no frame yet" if health.age_s is None else f"newest frame {health.age_s:.2f} s old"
            )
            detail = f": {health.last_error}" if health.last_error else ""
            raise CameraStalled(f"{self.name}: {health.state.value} ({age}){detail}", health.state)
        return frame

    def wait_for(self, after_seq: int, timeout_s: float) -> Frame | None:
        """Block (up to ``timeout_s``) for a frame newer than ``after_seq``; for tools and tests."""
        deadline = time.monotonic() + timeout_s
        with self._lock:
            while (self._latest is None or self._latest.seq <= after_seq) and not (
                self._closed or self._error or self._ended
            ):
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    break
                self._lock.wait(remaining)
            latest = self._latest
        return latest if latest is not None and latest.seq > after_seq else None

    def state(self, now: float | None = None) -> CameraState:
        return self.health(now).state

    def health(self, now: float | None = None) -> CameraHealth:
        t = self.clock() if now is None else now
        with self._lock:
            latest, error, misses = self._latest, self._error, self._misses
        age = None if latest is None else max(0.0, t - latest.t_capture_s)
        frames = 0 if latest is None else latest.seq
        if self._closed:
            state = CameraState.CLOSED
        elif error is not None:
            state = CameraState.FAILED
        elif self._ended:
            state = CameraState.ENDED
        elif self._t_start is None:
            state = CameraState.IDLE
        elif age is None:
            waited = t - self._t_start
            state = (
                CameraState.STARTING
                if waited <= self.first_frame_timeout_s
                else CameraState.STALLED
            )
        else:
            state = CameraState.STREAMING if age <= self.stall_timeout_s else CameraState.STALLED
        return CameraHealth(state, frames, age, misses, error)

    # ----- internals -----

    def _ensure_open(self) -> None:
        if not self._opened:
            self._open()
            self._opened = True
            log.info("camera.opened", camera=self.name)

    def _run(self) -> None:
        while not self._stop.is_set():
            if not self._capture_once(self.clock):
                break
        log.info("camera.capture_stopped", camera=self.name, frames=self._seq)

    def _capture_once(self, clock: Callable[[], float]) -> bool:
        """One grab; returns False when capture must stop (error or end of recording)."""
        try:
            raw = self._grab()
            if raw is None:
                with self._lock:
                    self._misses += 1
                    if self._ended:
                        self._lock.notify_all()
                return not self._ended
            grey = to_grey(raw, self.channel)
        except Exception as e:  # any backend failure ends capture; never restart by ourselves
            message = f"{type(e).__name__}: {e}"
            with self._lock:  # the state first: a failing log sink must not hide the fault
                self._error = message
                self._lock.notify_all()
            with contextlib.suppress(Exception):
                log.error("camera.failed", camera=self.name, error=message)
            return False
        t = clock()
        with self._lock:
            self._seq += 1
            self._latest = Frame(grey, t, self._seq)
            self._lock.notify_all()
        return True
