"""Attitude error of an accelerometer-referenced inclinometer under acceleration, and its removal.

The sensor model (docs/terrain.md, "Inclinometer under acceleration"; the simulator uses the same):

- The accelerometers measure specific force f = a + g*Z_u. In {B}, with the vehicle accelerating
  a_long along X_b and turning with the lateral (centripetal) acceleration v*omega along Y_b,
  f_B = (a_long, v*omega, 0) + g * (k_X, k_Y, k_Z), where (k_X, k_Y, k_Z) is the true up vector of
  eq 22-24. The *apparent* attitude is the roll and pitch whose up vector is f_B / |f_B|.
- Gyro stabilisation (the 3DM-GX1's) carries the true rotation at once and pulls the estimate
  toward the apparent attitude with time constant tau: the error e = apparent - true follows
  de/dt = (e_raw - e) / tau, per axis (roll, pitch). tau = 0 is a plain accelerometer
  inclinometer (e = e_raw). The indicated attitude is true + e.

At vw = 1.35 m/s^2 the steady roll error is atan(1.35/g) = 7.8 deg; braking at 1.5 m/s^2 gives
8.7 deg in pitch (DESIGN.md §3). :class:`AttitudeCompensator` runs the same filter on the
acceleration it derives from odometry (a_long from successive v, v*omega from v and omega) and
subtracts the predicted error.
"""

from __future__ import annotations

import math

from vehicle.params import G

_MAX_GAP_S = 1.0  # longer gaps restart the filter from its steady state


def apparent_attitude(
    roll_rad: float, pitch_rad: float, a_long_mps2: float, a_lat_mps2: float, g: float = G
) -> tuple[float, float]:
    """(roll, pitch) that the direction of the specific force indicates, in {B} conventions."""
    cp = math.cos(pitch_rad)
    fx = a_long_mps2 - g * math.sin(pitch_rad)
    fy = a_lat_mps2 + g * math.sin(roll_rad) * cp
    fz = g * math.cos(roll_rad) * cp
    norm = math.sqrt(fx * fx + fy * fy + fz * fz)
    if norm < 1e-9:
        return roll_rad, pitch_rad  # free fall: no reference at all; report no error
    return math.atan2(fy, fz), math.asin(max(-1.0, min(1.0, -fx / norm)))


def acceleration_error(
    roll_rad: float, pitch_rad: float, a_long_mps2: float, a_lat_mps2: float, g: float = G
) -> tuple[float, float]:
    """The unfiltered error e_raw = apparent - true (roll, pitch) in radians."""
    r, p = apparent_attitude(roll_rad, pitch_rad, a_long_mps2, a_lat_mps2, g)
    return r - roll_rad, p - pitch_rad


class AccelerationErrorFilter:
    """The first-order filter of the sensor model, stepped exactly for piecewise-constant input."""

    def __init__(self, tau_s: float) -> None:
        if not (math.isfinite(tau_s) and tau_s >= 0):
            raise ValueError("tau_s: must be a finite number >= 0")
        self.tau_s = tau_s
        self.error: tuple[float, float] | None = None  # (roll, pitch) in radians

    def step(self, dt_s: float, e_raw: tuple[float, float]) -> tuple[float, float]:
        if self.error is None or self.tau_s == 0.0 or dt_s <= 0:
            self.error = e_raw if (self.error is None or self.tau_s == 0.0) else self.error
            return self.error
        k = math.exp(-dt_s / self.tau_s)
        er, ep = self.error
        self.error = (e_raw[0] + (er - e_raw[0]) * k, e_raw[1] + (ep - e_raw[1]) * k)
        return self.error


class AttitudeCompensator:
    """Removes the acceleration error from the measured roll and pitch ({B}, radians).

    ``update`` is called once per cycle with the raw measured attitude and the odometry v, omega
    at ``now_s``. Between two calls the acceleration is taken as constant,
    a_long = dv/dt, and the lateral load as the interval's mean v times mean omega.
    """

    def __init__(self, tau_s: float, g: float = G) -> None:
        self._filter = AccelerationErrorFilter(tau_s)
        self._g = g
        self._last: tuple[float, float, float] | None = None  # (t, v, omega)

    @property
    def error_rad(self) -> tuple[float, float]:
        """The error currently subtracted (roll, pitch)."""
        return self._filter.error or (0.0, 0.0)

    def reset(self) -> None:
        self._filter.error = None
        self._last = None

    def update(
        self,
        now_s: float,
        roll_meas_rad: float,
        pitch_meas_rad: float,
        v_mps: float,
        omega_rad_s: float,
    ) -> tuple[float, float]:
        inputs = (now_s, roll_meas_rad, pitch_meas_rad, v_mps, omega_rad_s)
        if not all(math.isfinite(x) for x in inputs):
            return roll_meas_rad, pitch_meas_rad  # nothing sound to compensate with
        last = self._last
        self._last = (now_s, v_mps, omega_rad_s)
        er, ep = self.error_rad
        roll_est, pitch_est = roll_meas_rad - er, pitch_meas_rad - ep
        dt = -1.0 if last is None else now_s - last[0]
        if dt <= 0 or dt > _MAX_GAP_S:
            # (re)start at the steady state of the current motion, with no known acceleration
            e_raw = acceleration_error(
                roll_meas_rad, pitch_meas_rad, 0.0, v_mps * omega_rad_s, self._g
            )
            self._filter.error = None
            err = self._filter.step(0.0, e_raw)
        else:
            assert last is not None
            a_long = (v_mps - last[1]) / dt
            a_lat = 0.5 * (v_mps + last[1]) * 0.5 * (omega_rad_s + last[2])
            e_raw = acceleration_error(roll_est, pitch_est, a_long, a_lat, self._g)
            err = self._filter.step(dt, e_raw)
        return roll_meas_rad - err[0], pitch_meas_rad - err[1]
