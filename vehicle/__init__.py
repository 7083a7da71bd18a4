"""The vehicle stability model shared by the RCS supervisor, the MAS envelope and the simulator.

Pure functions and frozen dataclasses only: no I/O, no clocks.

Conventions (DESIGN.md §3), written down once here and tested in tests/vehicle/:

- {B}: X_b forward, Y_b left, Z_b up (right-handed). Roll and pitch are X-Y-Z fixed angles.
- Positive pitch is nose DOWN (k_Xb = -sin(pitch)). Positive roll is LEFT SIDE UP (k_Yb > 0).
- Positive omega is counter-clockwise seen from above (a left turn). Yaw is CCW from world +X.
- Internally angles are radians and rates rad/s; names carry the unit (``_rad``, ``_rad_s``,
  ``_deg``, ``_dps``). Accelerations are m/s^2, ``v*omega`` is m/s^2.
- Turnover kinds: a < a_lb -> ``pitch_forward``; a > a_ub -> ``pitch_backward``;
  v*omega > (v*omega)_ub -> ``roll_right``; v*omega < (v*omega)_lb -> ``roll_left``.
"""

from vehicle.params import G, VehicleParams
from vehicle.stability import (
    Bounds,
    Margins,
    PitchAction,
    PitchCase,
    RollRegion,
    bounds_at,
    classify_pitch,
    classify_roll,
    margins,
    omega_bounds,
    pitch_bounds,
    roll_bounds,
    statically_unstable,
    terrain_params,
)

__all__ = [
    "Bounds",
    "G",
    "Margins",
    "PitchAction",
    "PitchCase",
    "RollRegion",
    "VehicleParams",
    "bounds_at",
    "classify_pitch",
    "classify_roll",
    "margins",
    "omega_bounds",
    "pitch_bounds",
    "roll_bounds",
    "statically_unstable",
    "terrain_params",
]
