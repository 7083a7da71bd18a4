"""The ``[supervisor]`` config section: the mode plus the shared envelope's options."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

from vehicle.inclinometer import GYRO_STABILISATION_TAU_S
from vehicle.limits import LimitOptions


class Mode(StrEnum):
    """Supervisor modes (DESIGN.md §3), selectable in config and on the command line."""

    NONE = "none"  # operator command limited only by v_max, omega_max and a_c
    INCLINOMETER = "inclinometer"  # Table 2/3 on the current attitude: proprioceptive prior art
    PAPER = "paper"  # the paper as written: Table 2/3 and eq 29 on the single D_tr sample
    FULL = "full"  # the default: the paper plus every fix (vehicle/limits.py)


MODES = tuple(m.value for m in Mode)


@dataclass(frozen=True)
class SupervisorConfig(LimitOptions):
    """Everything the supervisor needs besides the vehicle: the envelope options and its own."""

    mode: str = field(
        default="full", metadata={"choices": MODES, "help": "none, inclinometer, paper or full"}
    )
    terrain_timeout_s: float = field(
        default=0.5,
        metadata={"gt": 0, "le": 10, "help": "no terrain packet for this long: stop and alarm"},
    )
    budget_violations: int = field(
        default=3,
        metadata={"ge": 1, "le": 1000, "help": "consecutive T_s <= T_a + RTT cycles that degrade"},
    )
    budget_recover: int = field(
        default=10,
        metadata={"ge": 1, "le": 10000, "help": "consecutive good cycles that end the degrade"},
    )
    compensate_inclinometer: bool = field(
        default=True,
        metadata={"help": "remove the acceleration error of the inclinometer (full mode)"},
    )
    inclinometer_tau_s: float = field(
        default=GYRO_STABILISATION_TAU_S,
        metadata={
            "ge": 0,
            "le": 10,
            "help": "the inclinometer's gyro-stabilisation time constant (the MAS's "
            "[inclinometer] filter_tau_s: set both to the device's), 0 = none",
        },
    )
