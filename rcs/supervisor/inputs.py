"""What the supervisor is given each step, and the check that turns bad input into a fault."""

from __future__ import annotations

import math
from dataclasses import dataclass

from vehicle.params import VehicleParams
from vehicle.prediction import MAX_SAMPLES, TerrainPrediction, TerrainStatus

_TILT = math.radians(89.0)  # |roll|, |pitch| beyond this: an inclinometer or model fault
_H_MIN_M = 0.01
_MAX_DISTANCE_M = 1000.0  # no prediction reaches this far; beyond it a value is garbage
_MAX_DELAY_S = 3600.0


@dataclass(frozen=True, slots=True)
class Intent:
    """The operator's V_cmd and the state of the safety controls.

    ``input_ok`` is False while the input device is missing (unplugged joystick): a stop.
    """

    v_mps: float = 0.0
    omega_rad_s: float = 0.0  # positive = left turn
    deadman: bool = True  # held (hold-to-drive)
    estop: bool = False  # latched e-stop
    input_ok: bool = True


@dataclass(frozen=True, slots=True)
class Measured:
    """The vehicle's measured state and the link's timing, as last reported by the MAS."""

    v_mps: float = 0.0
    omega_rad_s: float = 0.0
    roll_rad: float = 0.0  # inclinometer, in {B} conventions
    pitch_rad: float = 0.0
    # measured longitudinal acceleration (for the inclinometer error); None: not measured, the
    # supervisor takes dv/dt between consecutive readings (the terrain packets carry v only)
    a_mps2: float | None = None
    cg_height_m: float | None = None  # live CG height from the MAS; None = the configured one
    terrain_age_s: float = 0.0  # age of the terrain prediction being passed
    ta_s: float = 0.0  # the MAS's acquisition delay T_a
    rtt_s: float = 0.0  # link round trip 2 T_d
    link_ok: bool = True  # live authenticated link


def check_inputs(
    p: VehicleParams, now: float, intended: Intent, terrain: TerrainPrediction | None, m: Measured
) -> str | None:
    """None if every input is finite and plausible, else what is wrong (the fault's reason).

    Chained comparisons are False for NaN, so one expression catches NaN, infinities and
    out-of-range values on the fast path; the slow path names the culprit.
    """
    try:
        ok = _fast_ok(p, now, intended, terrain, m)
    except (TypeError, AttributeError):  # a value that is not a number at all
        ok = False
    if ok:
        return None
    return _culprit(p, now, intended, terrain, m)


def _plausible(p: VehicleParams) -> tuple[float, float]:
    """|v| and |omega| a measurement can have; beyond is sensor garbage."""
    return 2.0 * max(p.v_max_mps, p.v_rev_max_mps) + 0.5, 4.0 * p.omega_max_rad_s + 1.0


def _fast_ok(
    p: VehicleParams, now: float, intended: Intent, terrain: TerrainPrediction | None, m: Measured
) -> bool:
    v_lim, w_lim = _plausible(p)
    h = m.cg_height_m
    ok = (
        -1e9 < now < 1e12
        and -1e3 < intended.v_mps < 1e3
        and -1e3 < intended.omega_rad_s < 1e3
        and -v_lim <= m.v_mps <= v_lim
        and -w_lim <= m.omega_rad_s <= w_lim
        and -_TILT <= m.roll_rad <= _TILT
        and -_TILT <= m.pitch_rad <= _TILT
        and (m.a_mps2 is None or -50.0 <= m.a_mps2 <= 50.0)
        and (h is None or _H_MIN_M <= h <= 5.0)
        and 0.0 <= m.terrain_age_s < _MAX_DELAY_S
        and 0.0 <= m.ta_s < _MAX_DELAY_S
        and 0.0 <= m.rtt_s < _MAX_DELAY_S
    )
    if ok and terrain is not None:
        ok = (
            len(terrain.samples) <= MAX_SAMPLES
            and terrain.status in _STATUSES
            and 0.0 <= terrain.unknown_distance_m <= _MAX_DISTANCE_M
            and 0.0 <= terrain.sensed_distance_m <= _MAX_DISTANCE_M
            and 0.0 <= terrain.known_behind_m <= _MAX_DISTANCE_M
        )
        for s in terrain.samples:
            ok = (
                ok
                and -_MAX_DISTANCE_M <= s.distance_m <= _MAX_DISTANCE_M
                and -_TILT <= s.roll_rad <= _TILT
                and -_TILT <= s.pitch_rad <= _TILT
            )
    return bool(ok)


_STATUSES = frozenset(TerrainStatus)


def _culprit(
    p: VehicleParams, now: float, intended: Intent, terrain: TerrainPrediction | None, m: Measured
) -> str:
    v_lim, w_lim = _plausible(p)
    checks: list[tuple[str, float, float, float]] = [
        ("now", now, -1e9, 1e12),
        ("intended.v_mps", intended.v_mps, -1e3, 1e3),
        ("intended.omega_rad_s", intended.omega_rad_s, -1e3, 1e3),
        ("state.v_mps", m.v_mps, -v_lim, v_lim),
        ("state.omega_rad_s", m.omega_rad_s, -w_lim, w_lim),
        ("state.roll_rad", m.roll_rad, -_TILT, _TILT),
        ("state.pitch_rad", m.pitch_rad, -_TILT, _TILT),
        ("state.terrain_age_s", m.terrain_age_s, 0.0, _MAX_DELAY_S),
        ("state.ta_s", m.ta_s, 0.0, _MAX_DELAY_S),
        ("state.rtt_s", m.rtt_s, 0.0, _MAX_DELAY_S),
    ]
    if m.a_mps2 is not None:
        checks.append(("state.a_mps2", m.a_mps2, -50.0, 50.0))
    if m.cg_height_m is not None:
        checks.append(("state.cg_height_m", m.cg_height_m, _H_MIN_M, 5.0))
    if terrain is not None:
        if terrain.status not in _STATUSES:
            return f"terrain.status {terrain.status!r} is not a known status"
        if len(terrain.samples) > MAX_SAMPLES:
            return f"terrain has {len(terrain.samples)} samples, at most {MAX_SAMPLES} allowed"
        checks += [
            ("terrain.unknown_distance_m", terrain.unknown_distance_m, 0.0, _MAX_DISTANCE_M),
            ("terrain.sensed_distance_m", terrain.sensed_distance_m, 0.0, _MAX_DISTANCE_M),
            ("terrain.known_behind_m", terrain.known_behind_m, 0.0, _MAX_DISTANCE_M),
        ]
        for i, s in enumerate(terrain.samples):
            checks += [
                (
                    f"terrain.samples[{i}].distance_m",
                    s.distance_m,
                    -_MAX_DISTANCE_M,
                    _MAX_DISTANCE_M,
                ),
                (f"terrain.samples[{i}].roll_rad", s.roll_rad, -_TILT, _TILT),
                (f"terrain.samples[{i}].pitch_rad", s.pitch_rad, -_TILT, _TILT),
            ]
    for name, value, lo, hi in checks:
        if not isinstance(value, (int, float)) or isinstance(value, bool):
            return f"{name} is not a number ({type(value).__name__})"
        if math.isnan(value):
            return f"{name} is NaN"
        if math.isinf(value):
            return f"{name} is infinite"
        if not lo <= value <= hi:
            return f"{name} = {value:g} is outside [{lo:g}, {hi:g}]"
    return "inputs out of range"  # pragma: no cover - the fast path and this list agree
