"""The MAS telemetry recording (MCAP, JSON channels, crash-safe: common.recorder).

Channels (timestamps: the MAS's monotonic clock in ns, the same clock as every ``t_s``):

- ``mas/cycle`` every cycle: {cycle, t_s, frame_t_s, ta_ms, lateness_ms, v_mps, omega_rad_s,
  imu_roll_rad, imu_pitch_rad, imu_t_s, faults, fault_names, latch, prediction: {status,
  unknown_distance_m, sensed_distance_m, known_behind_m, samples: [[d, roll, pitch, flags]...]},
  command: {v, omega, seq}, motor: {v, omega}, envelope: {reason, v, omega}}; in loopback mode
  also ``truth`` (the simulated vehicle: pose, attitude, speeds, and the true attitude at D_tr).
- ``mas/line`` every cycle with a new frame: {t_s (frame capture), rows: [row or null per column]}.
- ``mas/imu`` at the inclinometer's own rate: {t_s, roll_rad, pitch_rad}.

One flush (one write(2)) per cycle; ``mas/imu`` samples wait for the next cycle's flush.
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from common.cli import UsageError
from common.recorder import Recorder, RecorderError
from mas.inclinometer.driver import InclinometerReading
from protocol.messages import FaultFlag, Telemetry
from vehicle.prediction import TerrainPrediction


def _ns(t_s: float) -> int:
    return max(0, int(t_s * 1e9))


def _f(x: float | None, nd: int = 6) -> float | None:
    if x is None or not math.isfinite(x):
        return None
    return round(float(x), nd)


def expand_path(pattern: str) -> Path:
    """A recording path from ``[daemon] record`` / ``--record`` (strftime codes expanded)."""
    return Path(time.strftime(pattern)) if "%" in pattern else Path(pattern)


def prediction_json(p: TerrainPrediction) -> dict[str, Any]:
    return {
        "status": p.status.name.lower(),
        "unknown_distance_m": _f(p.unknown_distance_m),
        "sensed_distance_m": _f(p.sensed_distance_m),
        "known_behind_m": _f(p.known_behind_m),
        "samples": [
            [_f(s.distance_m), _f(s.roll_rad), _f(s.pitch_rad), int(s.flags)] for s in p.samples
        ],
    }


def fault_names(flags: FaultFlag) -> list[str]:
    return [f.name for f in FaultFlag if f.name and f.value and flags & f]


class MasRecording:
    def __init__(self, path: Path, metadata: dict[str, str]) -> None:
        try:
            self.recorder = Recorder(path, metadata=metadata)
        except RecorderError as e:
            raise UsageError(f"--record / [daemon] record: {e}") from None
        self.path = path

    def imu(self, reading: InclinometerReading) -> None:
        self.recorder.write(
            "mas/imu",
            _ns(reading.t_s),
            {"t_s": reading.t_s, "roll_rad": reading.roll_rad, "pitch_rad": reading.pitch_rad},
        )

    def line(self, frame_t_s: float, rows: np.ndarray[Any, Any]) -> None:
        r = np.round(rows.astype(np.float64), 3)
        self.recorder.write(
            "mas/line",
            _ns(frame_t_s),
            {"t_s": frame_t_s, "rows": [None if math.isnan(x) else x for x in r.tolist()]},
        )

    def cycle(self, t_s: float, message: dict[str, Any]) -> None:
        self.recorder.write("mas/cycle", _ns(t_s), message)
        self.recorder.flush()

    def close(self) -> None:
        self.recorder.close()


def cycle_message(
    *,
    t_s: float,
    lateness_s: float,
    telemetry: Telemetry | None,
    frame_t_s: float | None,
    imu: InclinometerReading | None,
    command: tuple[float, float, int] | None,
    motor: tuple[float, float],
    latch: str | None,
    truth: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The ``mas/cycle`` message from what the cycle used and sent."""
    tm = telemetry
    msg: dict[str, Any] = {
        "cycle": tm.cycle if tm is not None else None,
        "t_s": t_s,
        "frame_t_s": frame_t_s,
        "ta_ms": _f(tm.ta_ms, 3) if tm is not None else None,
        "lateness_ms": round(lateness_s * 1e3, 4),
        "v_mps": _f(tm.v_mps) if tm is not None else None,
        "omega_rad_s": _f(tm.omega_rad_s) if tm is not None else None,
        "imu_roll_rad": _f(imu.roll_rad) if imu is not None else None,
        "imu_pitch_rad": _f(imu.pitch_rad) if imu is not None else None,
        "imu_t_s": imu.t_s if imu is not None else None,
        "faults": int(tm.faults) if tm is not None else 0,
        "fault_names": fault_names(tm.faults) if tm is not None else [],
        "latch": latch,
        "prediction": prediction_json(tm.terrain) if tm is not None else None,
        "command": None
        if command is None
        else {"v": _f(command[0]), "omega": _f(command[1]), "seq": command[2]},
        "motor": {"v": _f(motor[0]), "omega": _f(motor[1])},
        "envelope": None
        if tm is None
        else {
            "reason": tm.envelope.reason,
            "v": _f(tm.envelope.v_mps),
            "omega": _f(tm.envelope.omega_rad_s),
        },
    }
    if truth is not None:
        msg["truth"] = truth
    return msg
