"""The inclinometer under acceleration: one pure model, and its exact compensation.

Used by the simulated sensor (sim.tilt_sensor adds noise, bias and unplugging on top), the MAS
terrain model and the RCS supervisor. The model is documented once, in docs/terrain.md
("Inclinometer under acceleration").

- Forward model. An accelerometer-referenced inclinometer measures the direction of the specific
  force f = a_B + g Z_u (body frame), not of Z_u itself. For a tracked vehicle
  a_B = (a, v*omega, 0): longitudinal acceleration along X_b, centripetal acceleration along Y_b
  (left when turning left forward). :func:`apparent_attitude` is the roll and pitch of f's
  direction ({B} conventions: positive pitch nose down, positive roll left side up). Braking at
  a_c = 1.5 m/s^2 reads about 8.7 deg too far nose-down; v*omega = 1.35 m/s^2 reads about
  7.8 deg too far left-side-up.
- Low-pass. Gyro stabilisation (the 3DM-GX1's) carries the true rotation at once and pulls the
  estimate toward the apparent attitude with time constant tau, so the error, not the attitude,
  is low-passed: de/dt = (e_raw - e) / tau per axis, e_raw = apparent - true, indicated =
  true + e. :class:`AccelerationErrorFilter` steps it exactly for piecewise-constant input;
  tau = 0 is a plain accelerometer inclinometer (e = e_raw).
- Compensation. :func:`compensate_attitude` is the exact inverse of :func:`apparent_attitude`;
  :class:`AttitudeCompensator` is the exact inverse of the filtered sensor, step by step, given
  the same accelerations.
"""

from __future__ import annotations

import math

from vehicle.params import G

# The one default time constant of the gyro stabilisation (the 3DM-GX1's), used alike by the
# simulated sensor, the MAS terrain model's compensation and the RCS supervisor's. It is the
# conservative end (a short tau lets most of the acceleration error through); set the measured
# value of your device on both sides (docs/terrain.md, "Inclinometer under acceleration").
GYRO_STABILISATION_TAU_S = 0.2

_MAX_GAP_S = 1.0  # longer gaps restart the compensator from its steady state
_SOLVE_TOL_RAD = 1e-13
_SOLVE_ROUNDS = 20


def apparent_attitude(
    roll_rad: float, pitch_rad: float, a_mps2: float, vw_mps2: float, g: float = G
) -> tuple[float, float]:
    """(roll, pitch) that the direction of the specific force indicates at the true attitude,
    with longitudinal acceleration ``a_mps2`` and lateral load ``vw_mps2`` = v*omega."""
    cp = math.cos(pitch_rad)
    fx = a_mps2 - g * math.sin(pitch_rad)
    fy = vw_mps2 + g * math.sin(roll_rad) * cp
    fz = g * math.cos(roll_rad) * cp
    norm = math.sqrt(fx * fx + fy * fy + fz * fz)
    if norm < 1e-9:
        return roll_rad, pitch_rad  # free fall: no reference at all; report no error
    return math.atan2(fy, fz), math.asin(max(-1.0, min(1.0, -fx / norm)))


def acceleration_error(
    roll_rad: float, pitch_rad: float, a_mps2: float, vw_mps2: float, g: float = G
) -> tuple[float, float]:
    """The unfiltered error e_raw = apparent - true (roll, pitch) in radians."""
    r, p = apparent_attitude(roll_rad, pitch_rad, a_mps2, vw_mps2, g)
    return r - roll_rad, p - pitch_rad


def compensate_attitude(
    roll_rad: float, pitch_rad: float, a_mps2: float, vw_mps2: float, g: float = G
) -> tuple[float, float]:
    """The true (roll, pitch) from an unfiltered reading taken under acceleration: the exact
    inverse of :func:`apparent_attitude`.

    The reading gives the unit direction u of f; f = lam * u with |f - a_B| = g fixes lam > 0
    (the larger root of lam^2 - 2 lam (u . a_B) + |a_B|^2 - g^2 = 0), then Z_u = (f - a_B) / g.
    If no such lam exists (|a_B| > g with u pointing away) the reading is returned unchanged.
    """
    cp = math.cos(pitch_rad)
    ux, uy, uz = -math.sin(pitch_rad), math.sin(roll_rad) * cp, math.cos(roll_rad) * cp
    ua = ux * a_mps2 + uy * vw_mps2
    disc = ua * ua - (a_mps2 * a_mps2 + vw_mps2 * vw_mps2) + g * g
    if disc < 0.0:
        return roll_rad, pitch_rad
    lam = ua + math.sqrt(disc)
    kx = (lam * ux - a_mps2) / g
    ky = (lam * uy - vw_mps2) / g
    kz = lam * uz / g
    return math.atan2(ky, kz), -math.asin(max(-1.0, min(1.0, kx)))


class AccelerationErrorFilter:
    """The sensor's first-order error filter, stepped exactly for piecewise-constant input:
    e <- e_raw + (e - e_raw) * exp(-dt / tau)."""

    def __init__(self, tau_s: float) -> None:
        if not (math.isfinite(tau_s) and tau_s >= 0):
            raise ValueError("tau_s: must be a finite number >= 0")
        self.tau_s = tau_s
        self.error: tuple[float, float] | None = None  # (roll, pitch) in radians; None = unset

    def keep(self, dt_s: float) -> float:
        """The share of the old error left after ``dt_s`` (0 for tau = 0)."""
        if self.tau_s == 0.0:
            return 0.0
        return math.exp(-max(dt_s, 0.0) / self.tau_s)

    def step(self, dt_s: float, e_raw: tuple[float, float]) -> tuple[float, float]:
        """Advance by ``dt_s`` with ``e_raw`` held over the step; an unset filter starts at its
        steady state (e = e_raw)."""
        if self.error is None:
            self.error = e_raw
            return e_raw
        k = self.keep(dt_s)
        er, ep = self.error
        self.error = (e_raw[0] + (er - e_raw[0]) * k, e_raw[1] + (ep - e_raw[1]) * k)
        return self.error


class AttitudeCompensator:
    """Removes the acceleration error from measured roll and pitch ({B}, radians).

    :meth:`compensate` takes the accelerations over the last step; :meth:`update` derives them
    from odometry (the MAS). Each step solves the filtered sensor model for the true attitude
    t: indicated = t + e_raw(t) + (e_prev - e_raw(t)) * k, by fixed-point iteration (a
    contraction: e_raw changes with the attitude by a fraction |a_B|/g), so a reading made by
    that model is inverted to rounding (tests). Non-finite input is returned untouched.
    """

    def __init__(self, tau_s: float, g: float = G) -> None:
        self._filter = AccelerationErrorFilter(tau_s)
        self._g = g
        self._last: tuple[float, float, float] | None = None  # (t, v, omega) for update()

    @property
    def tau_s(self) -> float:
        return self._filter.tau_s

    @property
    def error_rad(self) -> tuple[float, float]:
        """The error currently subtracted (roll, pitch)."""
        return self._filter.error or (0.0, 0.0)

    def reset(self) -> None:
        self._filter.error = None
        self._last = None

    def compensate(
        self,
        dt_s: float,
        roll_meas_rad: float,
        pitch_meas_rad: float,
        a_mps2: float,
        vw_mps2: float,
    ) -> tuple[float, float]:
        """The true attitude from a reading ``dt_s`` after the previous one, with ``a_mps2``
        and ``vw_mps2`` held over the interval. The first call, or a gap (negative or over
        1 s), starts at the steady state of the current accelerations."""
        inputs = (dt_s, roll_meas_rad, pitch_meas_rad, a_mps2, vw_mps2)
        if not all(math.isfinite(x) for x in inputs):
            return roll_meas_rad, pitch_meas_rad  # nothing sound to compensate with
        g = self._g
        f = self._filter
        if f.error is None or dt_s < 0 or dt_s > _MAX_GAP_S or f.tau_s == 0.0:
            # steady state: the reading is the apparent attitude, inverted in closed form
            roll, pitch = compensate_attitude(roll_meas_rad, pitch_meas_rad, a_mps2, vw_mps2, g)
            f.error = (roll_meas_rad - roll, pitch_meas_rad - pitch)
            return roll, pitch
        k = f.keep(dt_s)
        er, ep = f.error
        roll, pitch = roll_meas_rad - er, pitch_meas_rad - ep
        e = f.error
        for _ in range(_SOLVE_ROUNDS):
            raw = acceleration_error(roll, pitch, a_mps2, vw_mps2, g)
            e = (raw[0] + (er - raw[0]) * k, raw[1] + (ep - raw[1]) * k)
            r1, p1 = roll_meas_rad - e[0], pitch_meas_rad - e[1]
            done = abs(r1 - roll) + abs(p1 - pitch) < _SOLVE_TOL_RAD
            roll, pitch = r1, p1
            if done:
                break
        f.error = e
        return roll, pitch

    def update(
        self,
        now_s: float,
        roll_meas_rad: float,
        pitch_meas_rad: float,
        v_mps: float,
        omega_rad_s: float,
    ) -> tuple[float, float]:
        """Once per cycle with the measured attitude and the odometry v, omega at ``now_s``.

        Between two calls the acceleration is taken as constant, a = dv/dt, and the lateral
        load as the interval's mean v times mean omega. The first call, or a gap (time not
        advancing, or over 1 s), restarts at the steady state with no known acceleration.
        """
        inputs = (now_s, roll_meas_rad, pitch_meas_rad, v_mps, omega_rad_s)
        if not all(math.isfinite(x) for x in inputs):
            return roll_meas_rad, pitch_meas_rad
        last = self._last
        self._last = (now_s, v_mps, omega_rad_s)
        dt = -1.0 if last is None else now_s - last[0]
        if dt <= 0 or dt > _MAX_GAP_S:
            self._filter.error = None
            return self.compensate(0.0, roll_meas_rad, pitch_meas_rad, 0.0, v_mps * omega_rad_s)
        assert last is not None
        a = (v_mps - last[1]) / dt
        vw = 0.5 * (v_mps + last[1]) * 0.5 * (omega_rad_s + last[2])
        return self.compensate(dt, roll_meas_rad, pitch_meas_rad, a, vw)
