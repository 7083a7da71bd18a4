"""The ``[haptics]`` config section: force-feedback backend, gain and axis directions."""

from __future__ import annotations

from dataclasses import dataclass, field

BACKENDS = ("auto", "spring", "constant", "rumble", "none")


@dataclass(frozen=True)
class HapticsConfig:
    enabled: bool = field(default=True, metadata={"help": "reflect the limits as joystick force"})
    backend: str = field(
        default="auto",
        metadata={
            "choices": BACKENDS,
            "help": "auto picks spring > constant (software spring) > rumble > none from the "
            "device's FF capabilities",
        },
    )
    gain: float = field(
        default=0.75, metadata={"ge": 0, "le": 1, "help": "device FF gain, fraction of full"}
    )
    autocenter_off: bool = field(
        default=True, metadata={"help": "turn the device's own centring spring off"}
    )
    invert_x: bool | None = field(
        default=None,
        metadata={"help": "X force direction reversed; default: as [joystick] omega_invert"},
    )
    invert_y: bool | None = field(
        default=None,
        metadata={"help": "Y force direction reversed; default: as [joystick] v_invert"},
    )
    coefficient_dx: float = field(
        default=10000.0,
        metadata={"ge": 0, "le": 10000, "help": "spring coefficient (Table 4: 10^4)"},
    )
    saturation_dx: float = field(
        default=10000.0,
        metadata={"ge": 0, "le": 10000, "help": "spring saturation (Table 4: 10^4)"},
    )
    v_deadband_dx: float = field(
        default=100.0,
        metadata={"ge": 0, "le": 10000, "help": "Y wall deadband above v_d (paper: 10^2)"},
    )
    deadband_scaling: str = field(
        default="hid-pidff",
        metadata={
            "choices": ("hid-pidff", "signed"),
            "help": "deadband DX -> Linux: x 0xFFFF/1e4 (hid-pidff) or x 0x7FFF/1e4",
        },
    )
