"""The ``sim`` motor backend: hands the commanded track speeds straight to the simulator.

For the virtual-time runner and tests: no serial port, no emulator, no event-loop waits (the
coroutines complete at once). ``sink(t, left_mps, right_mps)`` receives every command as
track speeds; ``readback()``, when given, returns the simulated track speeds for
``read_speeds`` (otherwise the last command is echoed back, like an ideal motor).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

from mas.motors.base import MotorDriver, MotorError, MotorState, MotorStatus
from mas.motors.codec import FaultFlags
from mas.motors.config import MotorsConfig
from mas.motors.kinematics import DriveGeometry

TrackSink = Callable[[float, float, float], None]


class SimMotorDriver(MotorDriver):
    name = "sim"

    def __init__(
        self,
        geometry: DriveGeometry,
        sink: TrackSink | None = None,
        *,
        readback: Callable[[], tuple[float, float]] | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        super().__init__()
        self.geometry = geometry
        self._sink = sink
        self._readback = readback
        self._clock = clock
        self._state = MotorState.CLOSED
        self._fault: str | None = None
        self._estop = False
        self._commanded = (0.0, 0.0)
        self._sent = 0
        self._last: tuple[float, float, float] | None = None

    @classmethod
    def from_config(
        cls,
        config: MotorsConfig,
        *,
        track_width_m: float,
        sink: TrackSink | None = None,
        readback: Callable[[], tuple[float, float]] | None = None,
        clock: Callable[[], float] = time.monotonic,
        **_: object,
    ) -> SimMotorDriver:
        return cls(config.geometry(track_width_m), sink, readback=readback, clock=clock)

    @property
    def status(self) -> MotorStatus:
        return MotorStatus(
            state=self._state,
            fault=self._fault,
            firmware="turnover-guard sim motors",
            commands_sent=self._sent,
            last_command=self._last,
            fault_flags=FaultFlags.EMERGENCY_STOP if self._estop else FaultFlags.NONE,
        )

    @property
    def commanded_rpm(self) -> tuple[float, float]:
        return self._commanded

    def inject_fault(self, reason: str) -> None:
        """Test hook: behave like a driver that lost its device."""
        self._state = MotorState.FAULT
        self._fault = reason

    async def open(self) -> None:
        if self._state is MotorState.FAULT and self._fault:
            raise MotorError(f"sim motors: {self._fault}")
        self._state = MotorState.READY
        self._fault = None
        self._command(0.0, 0.0)

    async def close(self) -> None:
        if self._state is MotorState.READY:
            self._command(0.0, 0.0)
        self._state = MotorState.CLOSED
        self._fault = None

    def _command(self, left_rpm: float, right_rpm: float) -> None:
        if self._estop:
            left_rpm = right_rpm = 0.0
        t = self._clock()
        self._commanded = (left_rpm, right_rpm)
        self._sent += 1
        self._last = (t, left_rpm, right_rpm)
        self._emit_command(t, left_rpm, right_rpm)
        if self._sink is not None:
            self._sink(t, *self.geometry.rpm_to_track(left_rpm, right_rpm))

    async def set_speeds(self, left_rpm: float, right_rpm: float) -> bool:
        if self._state is not MotorState.READY:
            return False
        limit = self.geometry.max_rpm
        if not (math.isfinite(left_rpm) and math.isfinite(right_rpm)):
            left_rpm = right_rpm = 0.0
        self._command(max(-limit, min(limit, left_rpm)), max(-limit, min(limit, right_rpm)))
        return True

    async def read_speeds(self) -> tuple[float, float] | None:
        if self._state is not MotorState.READY:
            return None
        if self._readback is None:
            return self._commanded
        left_mps, right_mps = self._readback()
        g = self.geometry
        return (
            g.left_direction * left_mps * g.rpm_per_mps,
            g.right_direction * right_mps * g.rpm_per_mps,
        )

    async def read_faults(self) -> FaultFlags | None:
        if self._state is not MotorState.READY:
            return None
        return self.status.fault_flags

    async def stop(self) -> bool:
        if self._state is MotorState.CLOSED:
            return False
        self._command(0.0, 0.0)
        return self._state is MotorState.READY

    async def emergency_stop(self) -> bool:
        if self._state is MotorState.CLOSED:
            return False
        self._estop = True
        self._command(0.0, 0.0)
        return True

    async def release_emergency_stop(self) -> bool:
        if self._state is not MotorState.READY:
            return False
        self._estop = False
        return True
