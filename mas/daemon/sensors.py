"""This cycle's sensor values for the core, and the sensor-loss watchdog.

Each cycle: the newest camera frame (the capture thread keeps only the newest; a frame is used
while it is younger than ``[camera] stall_timeout_s``, so a camera slower than the cycle gives
some cycles the same frame again), the newest inclinometer sample and the driver states, and the
motor readback -> :class:`mas.core.SensorInputs`. A stale or stalled camera or a stale or
unplugged inclinometer reaches the core as SensorHealth: the terrain becomes unknown and the
supervisor slows and stops. A loss longer than ``[watchdog] sensor_loss_stop_s`` is reported by
:meth:`SensorHub.losses`; the daemon turns it into a local fault stop on the MAS itself.
"""

from __future__ import annotations

from dataclasses import dataclass

from mas.camera import CameraState, FrameSource
from mas.camera.frames import Frame
from mas.core import SensorInputs
from mas.inclinometer.driver import InclinometerDriver, InclinometerReading, InclinometerState
from mas.terrain import SensorHealth

_CAMERA_HEALTH = {
    CameraState.STREAMING: SensorHealth.OK,
    CameraState.STARTING: SensorHealth.STALE,
    CameraState.STALLED: SensorHealth.STALE,
}
_IMU_HEALTH = {InclinometerState.OK: SensorHealth.OK, InclinometerState.STALE: SensorHealth.STALE}


@dataclass(frozen=True)
class Snapshot:
    """What one cycle used (also recorded)."""

    inputs: SensorInputs
    frame: Frame | None
    camera_state: CameraState
    imu_state: InclinometerState
    imu: InclinometerReading | None
    new_frame: bool  # not the frame the previous cycle used


class SensorHub:
    def __init__(
        self,
        camera: FrameSource,
        imu: InclinometerDriver,
        *,
        loss_stop_s: float,
        start_s: float,
    ) -> None:
        self.camera = camera
        self.imu = imu
        self.loss_stop_s = loss_stop_s
        self._camera_good = start_s
        self._imu_good = start_s
        self._last_seq = 0
        self.frames_used = 0
        self.frames_reused = 0
        self.camera_state = CameraState.IDLE
        self.imu_state = InclinometerState.UNPLUGGED

    def read(self, now: float, v_mps: float, omega_rad_s: float, motor_ok: bool) -> Snapshot:
        health = self.camera.health(now)
        cam_state = health.state
        frame = self.camera.latest() if cam_state is CameraState.STREAMING else None
        cam = _CAMERA_HEALTH.get(cam_state, SensorHealth.FAULT)
        if cam_state in (CameraState.STREAMING, CameraState.STARTING):
            self._camera_good = now
        new = frame is not None and frame.seq != self._last_seq
        if frame is not None:
            self.frames_used += 1
            self.frames_reused += not new
            self._last_seq = frame.seq
        imu_state = self.imu.state(now)
        reading = self.imu.latest
        if imu_state is InclinometerState.OK:
            self._imu_good = now
        attitude = (
            (reading.roll_rad, reading.pitch_rad)
            if reading is not None and imu_state is not InclinometerState.UNPLUGGED
            else None
        )
        self.camera_state, self.imu_state = cam_state, imu_state
        inputs = SensorInputs(
            image=frame.image if frame is not None else None,
            frame_t_s=frame.t_capture_s if frame is not None else None,
            camera=cam,
            attitude=attitude,
            inclinometer=_IMU_HEALTH.get(imu_state, SensorHealth.FAULT),
            v_mps=v_mps,
            omega_rad_s=omega_rad_s,
            motor_ok=motor_ok,
        )
        return Snapshot(inputs, frame, cam_state, imu_state, reading, new)

    def losses(self, now: float) -> dict[str, str | None]:
        """``{"camera": reason | None, "inclinometer": reason | None}``: a reason while that
        sensor has been lost for longer than ``loss_stop_s``."""
        out: dict[str, str | None] = {"camera": None, "inclinometer": None}
        lost = now - self._camera_good
        if lost > self.loss_stop_s:
            health = self.camera.health(now)
            detail = f": {health.last_error}" if health.last_error else ""
            out["camera"] = f"camera: {health.state.value} for {lost:.1f} s{detail}"
        lost = now - self._imu_good
        if lost > self.loss_stop_s:
            err = self.imu.stats.last_error
            detail = f": {err}" if err else ""
            out["inclinometer"] = f"inclinometer: {self.imu_state.value} for {lost:.1f} s{detail}"
        return out
