"""The simulated inclinometer: the shared sensor model plus what only a simulator needs.

The model itself (specific-force direction, gyro-stabilised first-order error filter with tau)
is ``vehicle.inclinometer``, the same one the MAS and the RCS compensate with; its one
description is docs/terrain.md ("Inclinometer under acceleration"). Per 10 ms simulation step:

    e     <- e_raw + (e - e_raw) * exp(-dt / tau)     e_raw = apparent - true (a, v*omega)
    roll  = true roll  + e_roll  + bias_roll  + noise
    pitch = true pitch + e_pitch + bias_pitch + noise

At rest the reading is the true attitude; braking (a < 0) reads nose-down and a left turn reads
left-side-up. With ``accel_error = false`` the acceleration error is dropped (an ideal sensor);
``tau_s = 0`` disables the filter. Noise is drawn per reading, the bias is constant; unplugging
is a world fault (``imu_unplug`` in sim.world).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sim.vehicle import Trajectory, VehicleState
from vehicle.inclinometer import (
    GYRO_STABILISATION_TAU_S,
    AccelerationErrorFilter,
    acceleration_error,
)


@dataclass(frozen=True)
class InclinometerModel:
    """Scenario table ``[inclinometer]``."""

    tau_s: float = field(
        default=GYRO_STABILISATION_TAU_S,
        metadata={"ge": 0, "le": 10, "help": "gyro-stabilisation time constant of the error"},
    )
    accel_error: bool = field(
        default=True, metadata={"help": "read the specific force (true) or gravity alone"}
    )
    noise_std_deg: float = field(
        default=0.1, metadata={"ge": 0, "le": 10, "help": "white noise per reading"}
    )
    bias_roll_deg: float = field(default=0.0, metadata={"ge": -10, "le": 10})
    bias_pitch_deg: float = field(default=0.0, metadata={"ge": -10, "le": 10})


class SimInclinometer:
    """Feed it every trajectory the vehicle drives; ``read()`` gives the sensor's roll and pitch."""

    def __init__(
        self, model: InclinometerModel, initial: VehicleState, rng: np.random.Generator
    ) -> None:
        self.model = model
        self._rng = rng
        self._filter = AccelerationErrorFilter(model.tau_s)
        self._true = (initial.roll_rad, initial.pitch_rad)
        if model.accel_error:  # start at the steady state of the initial motion
            self._filter.error = acceleration_error(
                initial.roll_rad, initial.pitch_rad, initial.a_mps2, initial.vw_mps2
            )
        else:
            self._filter.error = (0.0, 0.0)

    def update(self, traj: Trajectory) -> None:
        """Step the error filter over every step of ``traj``."""
        n = len(traj)
        if n == 0:
            return
        dt = traj.step_s
        if self.model.accel_error:
            roll, pitch, a, vw = (
                traj.roll_rad.tolist(),
                traj.pitch_rad.tolist(),
                traj.a_mps2.tolist(),
                traj.vw_mps2.tolist(),
            )
            for i in range(n):
                self._filter.step(dt, acceleration_error(roll[i], pitch[i], a[i], vw[i]))
        self._true = (float(traj.roll_rad[-1]), float(traj.pitch_rad[-1]))

    @property
    def error_rad(self) -> tuple[float, float]:
        """The acceleration error the reading carries now (before bias and noise)."""
        return self._filter.error or (0.0, 0.0)

    def read(self) -> tuple[float, float]:
        """One reading: (roll_rad, pitch_rad) with bias and fresh noise."""
        er, ep = self.error_rad
        m = self.model
        sd = math.radians(m.noise_std_deg)
        nr, npitch = self._rng.normal(0.0, sd, 2) if sd > 0 else (0.0, 0.0)
        return (
            self._true[0] + er + math.radians(m.bias_roll_deg) + float(nr),
            self._true[1] + ep + math.radians(m.bias_pitch_deg) + float(npitch),
        )
