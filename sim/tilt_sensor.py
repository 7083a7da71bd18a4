"""The simulated inclinometer: what an accelerometer-referenced tilt sensor reads on the vehicle.

The model (DESIGN.md §3, shared with the MAS-side compensation documented in docs/terrain.md):

    f_B   = (a, v*omega, 0) + g * (k_Xb, k_Yb, k_Zb)      specific force in {B}
    u     = f_B / |f_B|                                   its direction
    m    <- m + (1 - exp(-dt / tau)) * (u - m)            first-order low-pass, every sim step
    roll  = atan2(m_y, m_z) + bias_roll + noise
    pitch = -asin(m_x / |m|) + bias_pitch + noise

(k_Xb, k_Yb, k_Zb) is the up vector in {B} at the true attitude (eq 22-24), so at rest the
reading is the true attitude. Braking (a < 0) reads nose-down and a left turn reads left-side-up.
With ``accel_error = false`` the acceleration term is dropped (an ideal sensor, still filtered);
``tau_s = 0`` disables the filter. Noise is drawn per reading, the bias is constant.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from sim.vehicle import Trajectory, VehicleState
from vehicle import G


@dataclass(frozen=True)
class InclinometerModel:
    """Scenario table ``[inclinometer]``."""

    tau_s: float = field(
        default=0.2,
        metadata={"ge": 0, "le": 10, "help": "low-pass time constant on the specific force"},
    )
    accel_error: bool = field(
        default=True, metadata={"help": "read the specific force (true) or gravity alone"}
    )
    noise_std_deg: float = field(
        default=0.1, metadata={"ge": 0, "le": 10, "help": "white noise per reading"}
    )
    bias_roll_deg: float = field(default=0.0, metadata={"ge": -10, "le": 10})
    bias_pitch_deg: float = field(default=0.0, metadata={"ge": -10, "le": 10})


def specific_force_direction(
    roll_rad: np.ndarray, pitch_rad: np.ndarray, a_mps2: np.ndarray, vw_mps2: np.ndarray
) -> np.ndarray:
    """Unit specific-force vectors (..., 3) in {B} for the given true attitude and loads."""
    cp = np.cos(pitch_rad)
    f = np.stack(
        [
            a_mps2 - G * np.sin(pitch_rad),
            vw_mps2 + G * np.sin(roll_rad) * cp,
            G * np.cos(roll_rad) * cp,
        ],
        axis=-1,
    )
    out: np.ndarray = f / np.linalg.norm(f, axis=-1, keepdims=True)
    return out


def tilt_of(m: np.ndarray) -> tuple[float, float]:
    """(roll, pitch) of a (not necessarily unit) up-direction vector in {B}."""
    norm = float(np.linalg.norm(m))
    return math.atan2(float(m[1]), float(m[2])), -math.asin(max(-1.0, min(1.0, float(m[0]) / norm)))


class SimInclinometer:
    """Feed it every trajectory the vehicle drives; ``read()`` gives the sensor's roll and pitch."""

    def __init__(
        self, model: InclinometerModel, initial: VehicleState, rng: np.random.Generator
    ) -> None:
        self.model = model
        self._rng = rng
        self._m = self._direction(
            np.array([initial.roll_rad]),
            np.array([initial.pitch_rad]),
            np.array([initial.a_mps2]),
            np.array([initial.vw_mps2]),
        )[0]

    def _direction(
        self, roll: np.ndarray, pitch: np.ndarray, a: np.ndarray, vw: np.ndarray
    ) -> np.ndarray:
        if not self.model.accel_error:
            a, vw = np.zeros_like(a), np.zeros_like(vw)
        return specific_force_direction(roll, pitch, a, vw)

    def update(self, traj: Trajectory) -> None:
        """Run the low-pass over every step of ``traj`` (closed form of the per-step recurrence)."""
        n = len(traj)
        if n == 0:
            return
        u = self._direction(traj.roll_rad, traj.pitch_rad, traj.a_mps2, traj.vw_mps2)
        if self.model.tau_s <= 0:
            self._m = u[-1]
            return
        keep = math.exp(-traj.step_s / self.model.tau_s)
        # m_n = keep^n m_0 + sum_k (1 - keep) keep^(n-1-k) u_k
        w = (1.0 - keep) * keep ** np.arange(n - 1, -1, -1, dtype=np.float64)
        self._m = keep**n * self._m + w @ u

    @property
    def filtered_direction(self) -> np.ndarray:
        """The low-passed specific-force direction in {B} (before bias and noise)."""
        out: np.ndarray = self._m.copy()
        return out

    def read(self) -> tuple[float, float]:
        """One reading: (roll_rad, pitch_rad) with bias and fresh noise."""
        roll, pitch = tilt_of(self._m)
        m = self.model
        sd = math.radians(m.noise_std_deg)
        nr, npitch = self._rng.normal(0.0, sd, 2) if sd > 0 else (0.0, 0.0)
        return (
            roll + math.radians(m.bias_roll_deg) + float(nr),
            pitch + math.radians(m.bias_pitch_deg) + float(npitch),
        )
