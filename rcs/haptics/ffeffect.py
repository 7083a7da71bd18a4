"""Linux ``struct ff_effect`` (ctypes) and the DirectX -> Linux scaling, in one place each.

The layout mirrors <linux/input.h> and python-evdev's ``evdev.ff`` (a test checks they pack
byte-identically); it is defined here so that building and checking effects needs no evdev import.
``ctypes.sizeof(Effect)`` is 48 on x86-64 and 44 on 32-bit ARM (the periodic effect's
``custom_data`` pointer sets the union's alignment): never assume a literal size.
``evdev.InputDevice.upload_effect`` takes any ctypes structure with this layout.
"""

from __future__ import annotations

import ctypes
import math

from rcs.haptics.matcher import DX_FULL
from rcs.haptics.spring import AxisSprings, SpringParams

# Kernel ABI constants (include/uapi/linux/input-event-codes.h); a test checks them against evdev.
EV_FF = 0x15
FF_RUMBLE = 0x50
FF_PERIODIC = 0x51
FF_CONSTANT = 0x52
FF_SPRING = 0x53
FF_FRICTION = 0x54
FF_DAMPER = 0x55
FF_INERTIA = 0x56
FF_RAMP = 0x57
FF_GAIN = 0x60
FF_AUTOCENTER = 0x61

S16_MAX = 0x7FFF
U16_MAX = 0xFFFF

_u16, _s16, _u32 = ctypes.c_uint16, ctypes.c_int16, ctypes.c_uint32


class Replay(ctypes.Structure):
    _fields_ = [("length", _u16), ("delay", _u16)]  # ms; length 0 = play until stopped


class Trigger(ctypes.Structure):
    _fields_ = [("button", _u16), ("interval", _u16)]


class Envelope(ctypes.Structure):
    _fields_ = [
        ("attack_length", _u16),
        ("attack_level", _u16),
        ("fade_length", _u16),
        ("fade_level", _u16),
    ]


class Constant(ctypes.Structure):
    _fields_ = [("level", _s16), ("envelope", Envelope)]


class Ramp(ctypes.Structure):
    _fields_ = [("start_level", _s16), ("end_level", _s16), ("envelope", Envelope)]


class Condition(ctypes.Structure):
    _fields_ = [
        ("right_saturation", _u16),
        ("left_saturation", _u16),
        ("right_coeff", _s16),
        ("left_coeff", _s16),
        ("deadband", _u16),
        ("center", _s16),
    ]


class Periodic(ctypes.Structure):
    _fields_ = [
        ("waveform", _u16),
        ("period", _u16),
        ("magnitude", _s16),
        ("offset", _s16),
        ("phase", _u16),
        ("envelope", Envelope),
        ("custom_len", _u32),
        ("custom_data", ctypes.POINTER(_s16)),
    ]


class Rumble(ctypes.Structure):
    _fields_ = [("strong_magnitude", _u16), ("weak_magnitude", _u16)]


class EffectUnion(ctypes.Union):
    _fields_ = [
        ("constant", Constant),
        ("ramp", Ramp),
        ("periodic", Periodic),
        ("condition", Condition * 2),  # [0] X axis, [1] Y axis
        ("rumble", Rumble),
    ]


class Effect(ctypes.Structure):
    _fields_ = [
        ("type", _u16),
        ("id", _s16),  # -1 asks the kernel for a new slot; reuse the returned id to update
        ("direction", _u16),
        ("trigger", Trigger),
        ("replay", Replay),
        ("u", EffectUnion),
    ]


def effect_bytes(effect: Effect) -> bytes:
    """The bytes the kernel receives (what upload_effect sends)."""
    return bytes(memoryview(effect).cast("B"))


def round_half_away(x: float) -> int:
    """Round half away from zero (C's lround), not Python's round-half-to-even."""
    return int(math.copysign(math.floor(abs(x) + 0.5), x))


def dx_to_linux(spring: SpringParams, *, deadband_full: int = U16_MAX) -> Condition:
    """DirectX DICONDITION (range +/-10^4) -> Linux ff_condition_effect, hid-pidff's scaling.

    centre and coefficients: DX * 0x7FFF / 10^4; saturations and deadband: DX * 0xFFFF / 10^4;
    rounded half away from zero. Deadband scaling differs between stacks: pass
    ``deadband_full=0x7FFF`` for drivers that treat it like the centre. Inputs are clamped first.
    """
    s = spring.clamped()
    c = Condition()
    c.center = round_half_away(s.center * S16_MAX / DX_FULL)
    c.right_coeff = round_half_away(s.right_coeff * S16_MAX / DX_FULL)
    c.left_coeff = round_half_away(s.left_coeff * S16_MAX / DX_FULL)
    c.right_saturation = round_half_away(s.right_saturation * U16_MAX / DX_FULL)
    c.left_saturation = round_half_away(s.left_saturation * U16_MAX / DX_FULL)
    c.deadband = round_half_away(s.deadband * deadband_full / DX_FULL)
    return c


def spring_effect(
    springs: AxisSprings, effect_id: int = -1, *, deadband_full: int = U16_MAX
) -> Effect:
    """One FF_SPRING effect with condition[0] = X (omega) and condition[1] = Y (v), infinite replay."""
    e = Effect()
    e.type = FF_SPRING
    e.id = effect_id
    e.direction = 0  # unused by condition effects
    e.replay.length = 0
    e.replay.delay = 0
    e.u.condition[0] = dx_to_linux(springs.x, deadband_full=deadband_full)
    e.u.condition[1] = dx_to_linux(springs.y, deadband_full=deadband_full)
    return e


def constant_effect(fx_dx: float, fy_dx: float, effect_id: int = -1) -> Effect:
    """FF_CONSTANT pushing with (fx, fy) DX units in device axes (x right, y back).

    Linux encodes a constant force as a level and the direction it comes FROM (0x4000 = from
    the left, pushing right); ff-memless resolves it as x = level sin(t), y = -level cos(t).
    """
    e = Effect()
    e.type = FF_CONSTANT
    e.id = effect_id
    magnitude = min(math.hypot(fx_dx, fy_dx), DX_FULL)
    e.u.constant.level = round_half_away(magnitude * S16_MAX / DX_FULL)
    if magnitude > 0.0:
        turn = math.atan2(fx_dx, -fy_dx) / (2.0 * math.pi)  # in (-1/2, 1/2]
        e.direction = round_half_away(turn * 0x10000) % 0x10000
    e.replay.length = 0
    return e


def rumble_effect(strength: float, effect_id: int = -1, length_ms: int = 0) -> Effect:
    """FF_RUMBLE at ``strength`` in [0, 1] (strong motor full, weak motor half)."""
    e = Effect()
    e.type = FF_RUMBLE
    e.id = effect_id
    k = max(0.0, min(1.0, strength))
    e.u.rumble.strong_magnitude = round_half_away(k * U16_MAX)
    e.u.rumble.weak_magnitude = round_half_away(0.5 * k * U16_MAX)
    e.replay.length = length_ms
    return e
