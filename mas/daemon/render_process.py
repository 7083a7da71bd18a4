"""Loopback mode's camera renderer in its own process, out of the MAS event loop's way.

Rendering a simulated frame takes 1.5-2 ms of Python and numpy. In the MAS process the capture
thread holding the interpreter for that long delayed the sensing cycle's wake-up and stretched
its compute (benchmarked: lateness p99 3-24 ms, compute p99 13-28 ms at T_s = 20 ms, against
0.8-2.4 and 6.6-8.5 ms with rendering removed). A real camera's capture thread waits in the
kernel with the interpreter released; with the renderer in a child process the simulated one
does the same: it sends the true pose down a pipe and waits for the image bytes.

``RenderProcess(scenario, head)`` starts the child (multiprocessing ``spawn``: nothing of the
parent's threads or event loop is inherited) and waits until its renderer is built;
``render(state)`` is called from the capture thread; ``close()`` ends the child. A child that
died or stopped answering makes ``render`` return None: the camera reports a stall, and the
MAS's sensor-loss stop does the rest (stop when in doubt).
"""

from __future__ import annotations

import contextlib
import multiprocessing
import multiprocessing.connection
import threading
from typing import Any

import numpy as np
from numpy.typing import NDArray

from mas.perception.geometry import SensorHead
from sim.scenario import Scenario
from sim.vehicle import VehicleState

READY = "ready"
_REPLY_TIMEOUT_S = 1.0


def _serve(conn: multiprocessing.connection.Connection, scenario: Scenario, head: Any) -> None:
    """The child: build the scenario's renderer, then one image per pose until told to stop."""
    from sim.render import LaserRenderer

    renderer = LaserRenderer(scenario.terrain, scenario.render, seed=scenario.seed)
    renderer.head = head
    conn.send(READY)
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        image = renderer.render(msg).image
        conn.send_bytes(np.ascontiguousarray(image, dtype=np.uint8).tobytes())


class RenderProcess:
    def __init__(self, scenario: Scenario, head: SensorHead, *, start_timeout_s: float = 30.0):
        r = scenario.render
        self.shape = (r.height_px, r.width_px)
        ctx = multiprocessing.get_context("spawn")
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(
            target=_serve, args=(child, scenario, head), name="mas-sim-render", daemon=True
        )
        self._proc.start()
        child.close()
        self._lock = threading.Lock()
        self.failed: str | None = None
        if not self._conn.poll(start_timeout_s) or self._conn.recv() != READY:
            self.close()
            raise RuntimeError(f"the renderer process did not start within {start_timeout_s} s")

    @property
    def alive(self) -> bool:
        return self.failed is None and self._proc.is_alive()

    def render(self, state: VehicleState) -> NDArray[np.uint8] | None:
        """The frame at ``state``; None once the child has failed (the camera then stalls)."""
        if self.failed is not None:
            return None
        with self._lock:
            try:
                self._conn.send(state)
                if not self._conn.poll(_REPLY_TIMEOUT_S):
                    self.failed = f"no frame within {_REPLY_TIMEOUT_S} s"
                    return None
                data = self._conn.recv_bytes()
            except (EOFError, OSError) as e:
                self.failed = f"renderer process gone ({type(e).__name__})"
                return None
        if len(data) != self.shape[0] * self.shape[1]:
            self.failed = f"a frame of {len(data)} bytes, not {self.shape[1]}x{self.shape[0]}"
            return None
        return np.frombuffer(data, dtype=np.uint8).reshape(self.shape)

    def close(self, timeout_s: float = 2.0) -> None:
        with contextlib.suppress(OSError, ValueError):  # a child already gone
            self._conn.send(None)
        self._proc.join(timeout_s)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join(timeout_s)
        self._conn.close()
