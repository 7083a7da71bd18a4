"""The ``[joystick]`` config section: which device, which axes and buttons, calibration."""

from __future__ import annotations

from dataclasses import dataclass, field

from rcs.input.codes import ABS_CODES, BUTTON_CODES, parse_code


@dataclass(frozen=True)
class JoystickConfig:
    device: str = field(
        default="",
        metadata={
            "help": "event device path, best a stable /dev/input/by-id/...-event-joystick; "
            "empty = find by name"
        },
    )
    name: str = field(
        default="",
        metadata={"help": "case-insensitive part of the device name, used when device is empty"},
    )
    v_axis: str = field(default="ABS_Y", metadata={"help": "axis for translational velocity"})
    v_invert: bool = field(
        default=True, metadata={"help": "raw axis grows when pulled BACK (evdev and DirectX)"}
    )
    omega_axis: str = field(default="ABS_X", metadata={"help": "axis for turn rate"})
    omega_invert: bool = field(
        default=True, metadata={"help": "raw axis grows to the RIGHT, a right turn is omega < 0"}
    )
    dead_zone: float = field(
        default=0.05,
        metadata={"ge": 0, "lt": 0.5, "help": "extra dead zone, fraction of half travel"},
    )
    expo: float = field(
        default=0.0, metadata={"ge": 0, "le": 1, "help": "matcher expo, 0 = linear (the paper)"}
    )
    deadman_button: str = field(
        default="BTN_TRIGGER",
        metadata={"help": "hold-to-drive button; 'none' disables it (not recommended)"},
    )
    estop_button: str = field(
        default="BTN_THUMB", metadata={"help": "latching e-stop button; 'none' disables it"}
    )
    neutral: float = field(
        default=0.05,
        metadata={"gt": 0, "lt": 0.5, "help": "|position| below this counts as neutral"},
    )
    reconnect_s: float = field(
        default=1.0, metadata={"gt": 0, "le": 60, "help": "retry period after an unplug"}
    )

    def __post_init__(self) -> None:
        for key, table in (("v_axis", ABS_CODES), ("omega_axis", ABS_CODES)):
            try:
                parse_code(getattr(self, key), table)
            except ValueError as e:
                raise ValueError(f"{key}: {e}; set it to an axis name") from None
        for key in ("deadman_button", "estop_button"):
            value = getattr(self, key)
            if value.strip().lower() != "none":
                try:
                    parse_code(value, BUTTON_CODES)
                except ValueError as e:
                    raise ValueError(f"{key}: {e}; set it to a button name or 'none'") from None
        if self.v_axis.strip().upper() == self.omega_axis.strip().upper():
            raise ValueError("omega_axis: same axis as v_axis; use two different axes")

    def button(self, key: str) -> int | None:
        value = getattr(self, key)
        return None if value.strip().lower() == "none" else parse_code(value, BUTTON_CODES)

    @property
    def v_code(self) -> int:
        return parse_code(self.v_axis, ABS_CODES)

    @property
    def omega_code(self) -> int:
        return parse_code(self.omega_axis, ABS_CODES)
