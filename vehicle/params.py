"""Vehicle parameters: Table 5 of the paper plus what it leaves out (track length, reverse speed)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

G = 9.80665  # standard gravity, m/s^2


@dataclass(frozen=True)
class VehicleParams:
    """Physical limits of the tracked vehicle. Defaults are Table 5 (h = 0.70 m, the conservative one)."""

    v_max_mps: float = field(
        default=0.86, metadata={"gt": 0, "le": 10, "help": "top forward speed"}
    )
    v_rev_max_mps: float = field(
        default=0.43, metadata={"gt": 0, "le": 10, "help": "top reverse speed"}
    )
    omega_max_dps: float = field(
        default=90.0, metadata={"gt": 0, "le": 720, "help": "top turn rate"}
    )
    a_c_mps2: float = field(
        default=1.5,
        metadata={"gt": 0, "le": 20, "help": "normal acceleration of the trapezoidal profile"},
    )
    track_width_m: float = field(
        default=0.48,
        metadata={"gt": 0, "le": 5, "help": "distance between track centre lines, W_b"},
    )
    track_length_m: float = field(
        default=0.70, metadata={"gt": 0, "le": 10, "help": "ground contact length of a track, L_fr"}
    )
    cg_height_m: float = field(
        default=0.70,
        metadata={
            "gt": 0,
            "le": 5,
            "help": "height of the centre of gravity above the ground plane",
        },
    )
    d_tr_m: float = field(
        default=0.68, metadata={"gt": 0, "le": 20, "help": "reference look-ahead distance D_tr"}
    )

    def __post_init__(self) -> None:
        for name in (
            "v_max_mps",
            "v_rev_max_mps",
            "omega_max_dps",
            "a_c_mps2",
            "track_width_m",
            "track_length_m",
            "cg_height_m",
            "d_tr_m",
        ):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(
                    f"{name}: expected a finite positive number, got {value!r}; set it to a positive value"
                )

    @property
    def omega_max_rad_s(self) -> float:
        return math.radians(self.omega_max_dps)

    @property
    def stopping_distance_m(self) -> float:
        """Distance to brake from v_max at a_c (assumption 7 wants this below D_tr)."""
        return self.v_max_mps**2 / (2 * self.a_c_mps2)

    def with_cg_height(self, cg_height_m: float) -> VehicleParams:
        """The same vehicle with a new CG height (a payload or manipulator moved)."""
        return replace(self, cg_height_m=cg_height_m)
