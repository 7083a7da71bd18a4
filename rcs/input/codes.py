"""Linux input event codes by name, for config validation without importing evdev.

Only the codes a joystick config names: absolute axes and gamepad/joystick buttons (values from
include/uapi/linux/input-event-codes.h; a test checks them against evdev.ecodes). A config may
also give a raw number ("0x12c" or "300") for anything else.
"""

from __future__ import annotations

EV_SYN, EV_KEY, EV_ABS, EV_FF = 0x00, 0x01, 0x03, 0x15
SYN_REPORT, SYN_DROPPED = 0, 3

ABS_CODES = {
    "ABS_X": 0x00,
    "ABS_Y": 0x01,
    "ABS_Z": 0x02,
    "ABS_RX": 0x03,
    "ABS_RY": 0x04,
    "ABS_RZ": 0x05,
    "ABS_THROTTLE": 0x06,
    "ABS_RUDDER": 0x07,
    "ABS_WHEEL": 0x08,
    "ABS_GAS": 0x09,
    "ABS_BRAKE": 0x0A,
    "ABS_HAT0X": 0x10,
    "ABS_HAT0Y": 0x11,
}

BUTTON_CODES = {
    "BTN_TRIGGER": 0x120,
    "BTN_THUMB": 0x121,
    "BTN_THUMB2": 0x122,
    "BTN_TOP": 0x123,
    "BTN_TOP2": 0x124,
    "BTN_PINKIE": 0x125,
    "BTN_BASE": 0x126,
    "BTN_BASE2": 0x127,
    "BTN_BASE3": 0x128,
    "BTN_BASE4": 0x129,
    "BTN_BASE5": 0x12A,
    "BTN_BASE6": 0x12B,
    "BTN_SOUTH": 0x130,
    "BTN_EAST": 0x131,
    "BTN_C": 0x132,
    "BTN_NORTH": 0x133,
    "BTN_WEST": 0x134,
    "BTN_Z": 0x135,
    "BTN_TL": 0x136,
    "BTN_TR": 0x137,
    "BTN_TL2": 0x138,
    "BTN_TR2": 0x139,
    "BTN_SELECT": 0x13A,
    "BTN_START": 0x13B,
    "BTN_MODE": 0x13C,
    "BTN_THUMBL": 0x13D,
    "BTN_THUMBR": 0x13E,
}


def parse_code(text: str, table: dict[str, int]) -> int:
    """A code from its name (case-insensitive) or a number; ValueError says what is allowed."""
    name = text.strip().upper()
    if name in table:
        return table[name]
    try:
        value = int(text.strip(), 0)
    except ValueError:
        raise ValueError(
            f"unknown code {text!r}; use one of {', '.join(table)} or a number like 0x12c"
        ) from None
    if not 0 <= value <= 0x2FF:
        raise ValueError(f"code {text!r} is out of range 0..0x2ff")
    return value
