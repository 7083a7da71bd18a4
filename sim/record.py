"""The per-cycle record of a run: what the plots (the paper's Fig. 21-23) and analyses read.

Every runner (the phase-1 ground-truth driver, the virtual-time runner with the real MAS and RCS
cores) appends one :class:`CycleRow` per control cycle to a :class:`RecordBuilder`; ``build()``
gives a :class:`RunRecord` of equal-length numpy columns, saved and loaded as ``.npz``.

Units: SI and radians; the joystick columns are DirectX-style units (-10^4..10^4) with positive
meaning a positive command (forward, left turn), before any device axis inversion.
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from common.files import atomic_write_bytes
from sim.vehicle import VehicleState

NAN = math.nan


@dataclass(frozen=True)
class CycleRow:
    """One control cycle: the true state at its start, what was asked and what was commanded."""

    t_s: float
    # true state (the referee's truth) at the start of the cycle
    x_m: float
    y_m: float
    yaw_rad: float
    z_m: float
    roll_rad: float
    pitch_rad: float
    v_mps: float
    omega_rad_s: float
    a_mps2: float
    vw_mps2: float
    # operator intent (V_cmd), supervisor limits and the command sent (V_d after the ramp)
    v_cmd_mps: float
    omega_cmd_rad_s: float
    v_d_mps: float
    omega_lb_rad_s: float
    omega_ub_rad_s: float
    v_out_mps: float
    omega_out_rad_s: float
    v_none_mps: float  # what `none` would have commanded from the same state
    omega_none_rad_s: float
    restricted: bool  # output differs from `none` beyond 1e-3 m/s or 0.1 deg/s
    stopped: bool  # held at zero by the deadman, a watchdog or the e-stop
    deadman: bool
    # terrain attitude at D_tr ahead: the supervisor's prediction and the truth
    pred_roll_rad: float = NAN
    pred_pitch_rad: float = NAN
    true_roll_dtr_rad: float = NAN
    true_pitch_dtr_rad: float = NAN
    incl_roll_rad: float = NAN  # the inclinometer's reading
    incl_pitch_rad: float = NAN
    # joystick (c) and (d) panels: position and spring parameters per axis
    joy_x: float = NAN  # omega axis
    joy_y: float = NAN  # v axis
    ff_x_center: float = NAN
    ff_x_deadband: float = NAN
    ff_y_center: float = NAN
    ff_y_deadband: float = NAN
    # the referee's margins, smallest over the cycle's steps (units of g)
    margin_pitch_backward: float = NAN
    margin_pitch_forward: float = NAN
    margin_roll_right: float = NAN
    margin_roll_left: float = NAN
    fault_camera_stall: bool = False
    fault_imu_unplug: bool = False
    fault_link_drop: bool = False


COLUMNS: tuple[str, ...] = tuple(f.name for f in fields(CycleRow))
_BOOL_COLUMNS = frozenset(f.name for f in fields(CycleRow) if f.type in ("bool", bool))


class RunRecord:
    """Columns of per-cycle values (``record["v_mps"]``) plus run metadata."""

    def __init__(self, columns: dict[str, NDArray[Any]], meta: dict[str, Any]) -> None:
        missing = [c for c in COLUMNS if c not in columns]
        if missing:
            raise ValueError(f"record: missing columns {', '.join(missing)}")
        lengths = {len(columns[c]) for c in COLUMNS}
        if len(lengths) > 1:
            raise ValueError("record: columns differ in length")
        self._columns = {c: np.asarray(columns[c]) for c in COLUMNS}
        self.meta = dict(meta)

    def __getitem__(self, name: str) -> NDArray[Any]:
        return self._columns[name]

    def __len__(self) -> int:
        return len(self._columns["t_s"])

    def state(self, i: int) -> VehicleState:
        """The true vehicle state at the start of cycle ``i``."""
        c = self._columns
        return VehicleState(
            *(
                float(c[name][i])
                for name in (
                    "t_s",
                    "x_m",
                    "y_m",
                    "yaw_rad",
                    "z_m",
                    "roll_rad",
                    "pitch_rad",
                    "v_mps",
                    "omega_rad_s",
                    "a_mps2",
                    "vw_mps2",
                )
            )
        )

    @property
    def cycle_period_s(self) -> float:
        return float(self.meta.get("cycle_period_s", 0.1))

    def save(self, path: str | Path) -> None:
        """Write an .npz (atomically): one array per column and the metadata as JSON."""
        buf = io.BytesIO()
        arrays: dict[str, Any] = {"__meta__": np.array(json.dumps(self.meta, sort_keys=True))}
        arrays.update(self._columns)
        np.savez_compressed(buf, **arrays)
        atomic_write_bytes(path, buf.getvalue())

    @staticmethod
    def load(path: str | Path) -> RunRecord:
        with np.load(path, allow_pickle=False) as z:
            meta = json.loads(str(z["__meta__"]))
            return RunRecord({c: z[c] for c in COLUMNS if c in z.files}, meta)


class RecordBuilder:
    """Collects rows as a run goes; cheap to append (one tuple per cycle)."""

    def __init__(self, **meta: Any) -> None:
        self.meta = meta
        self._rows: list[tuple[Any, ...]] = []

    def append(self, row: CycleRow) -> None:
        self._rows.append(tuple(getattr(row, c) for c in COLUMNS))

    def __len__(self) -> int:
        return len(self._rows)

    def build(self) -> RunRecord:
        cols: dict[str, NDArray[Any]] = {}
        for i, name in enumerate(COLUMNS):
            values = [r[i] for r in self._rows]
            dtype = np.bool_ if name in _BOOL_COLUMNS else np.float64
            cols[name] = np.array(values, dtype=dtype)
        return RunRecord(cols, self.meta)
