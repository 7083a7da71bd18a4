"""FF backends against a fake evdev device: selection, in-place updates, slots, clean-up, errors."""

import ctypes
import math
import os
from pathlib import Path

import pytest

from rcs.haptics.backends import (
    HapticsError,
    NativeSpring,
    NoForce,
    RumbleCue,
    SoftwareSpring,
    choose_backend,
)
from rcs.haptics.config import HapticsConfig
from rcs.haptics.ffeffect import (
    EV_FF,
    FF_AUTOCENTER,
    FF_CONSTANT,
    FF_GAIN,
    FF_RUMBLE,
    FF_SPRING,
    Effect,
    spring_effect,
)
from rcs.haptics.matcher import Matcher
from rcs.haptics.spring import AxisSprings, oriented, reflect
from tests.input.fake_evdev import FakeDevice

R = math.radians
W_MAX = R(90)
M = Matcher.for_vehicle(0.86, 0.43, W_MAX)


def springs(v_d: float = 0.43, lo: float = -W_MAX, hi: float = W_MAX) -> AxisSprings:
    return oriented(reflect(M, v_d, lo, hi), invert_x=True, invert_y=True)


@pytest.fixture
def dev():
    d = FakeDevice()
    yield d
    d.close()


@pytest.mark.parametrize(
    ("ff", "kind"),
    [
        ((FF_SPRING, FF_CONSTANT, FF_RUMBLE), "spring"),
        ((FF_CONSTANT, FF_RUMBLE), "constant"),
        ((FF_RUMBLE,), "rumble"),
        ((), "none"),
    ],
)
def test_auto_picks_the_best_backend_the_device_has(ff, kind):
    """spring > constant (software spring) > rumble > none, from capabilities()[EV_FF]."""
    d = FakeDevice(ff=ff)
    try:
        assert choose_backend(d, HapticsConfig()).kind == kind
    finally:
        d.close()


def test_no_slots_or_read_only_means_no_force():
    """ff_effects_count 0, or a device opened read-only, gets the no-force backend."""
    d = FakeDevice(slots=0)
    ro = FakeDevice(writable=False)
    try:
        assert choose_backend(d, HapticsConfig()).kind == "none"
        assert choose_backend(ro, HapticsConfig(), writable=False).kind == "none"
        with pytest.raises(HapticsError, match="read-only"):
            choose_backend(ro, HapticsConfig(backend="spring"), writable=False)
    finally:
        d.close()
        ro.close()


def test_forced_backend_the_device_lacks_is_a_clear_error():
    """haptics.backend = 'spring' on a rumble pad names the device and the fix."""
    d = FakeDevice(name="Rumble Pad", ff=(FF_RUMBLE,))
    try:
        with pytest.raises(HapticsError, match=r"Rumble Pad .*backend = 'auto'"):
            choose_backend(d, HapticsConfig(backend="spring"))
        assert choose_backend(d, HapticsConfig(enabled=False)).kind == "none"
    finally:
        d.close()


def test_native_spring_setup_upload_start_and_update_in_place(dev):
    """Gain and autocentre set; first apply uploads id -1 and starts it; later changes reuse the id."""
    b = NativeSpring(dev, HapticsConfig(gain=0.5))
    b.start()
    assert dev.writes[:2] == [(EV_FF, FF_GAIN, 32768), (EV_FF, FF_AUTOCENTER, 0)]
    b.apply(springs())
    assert b.effect_id == 0 and dev.playing == {0}
    assert (EV_FF, 0, 1) in dev.writes
    assert dev.uploads[0] == bytes(memoryview(spring_effect(springs(), -1)).cast("B"))
    b.apply(springs())  # unchanged: nothing sent
    assert len(dev.uploads) == 1
    b.apply(springs(v_d=0.2))
    assert len(dev.uploads) == 2 and list(dev.effects) == [0]
    assert dev.effects[0] == bytes(memoryview(spring_effect(springs(v_d=0.2), 0)).cast("B"))


def test_old_evdev_without_id_writeback_does_not_leak_slots():
    """With an evdev that does not write the id back, updates still go to the returned id: no ENOSPC."""
    d = FakeDevice(slots=2, writeback_id=False)
    try:
        b = NativeSpring(d, HapticsConfig())
        b.start()
        for k in range(20):
            b.apply(springs(v_d=0.02 * k))
        assert b.failed is None and list(d.effects) == [0] and len(d.uploads) == 20
    finally:
        d.close()


def test_close_stops_and_erases(dev):
    """On exit the effect is stopped and erased (effects belong to the fd)."""
    b = NativeSpring(dev, HapticsConfig())
    b.start()
    b.apply(springs())
    b.close()
    assert dev.effects == {} and dev.erased == [0] and (EV_FF, 0, 0) in dev.writes
    b.close()  # idempotent
    assert dev.erased == [0]


def test_unplug_disables_the_backend_without_raising(dev):
    """A device error (ENODEV on unplug) sets ``failed`` once; later calls are no-ops."""
    b = NativeSpring(dev, HapticsConfig())
    b.start()
    b.apply(springs())
    dev.unplug()
    b.apply(springs(v_d=0.1))
    assert b.failed is not None and "No such device" in b.failed
    b.apply(springs(v_d=0.2))
    b.close()


def test_software_spring_sends_eq30_as_constant_force(dev):
    """Stick pushed 1000 DX units past the v_d wall: a 1000-unit constant force pushing it back."""
    b = SoftwareSpring(dev, HapticsConfig())
    b.start()
    s = springs(v_d=0.43)  # device Y wall at raw -5000 - 100 (pushed forward is raw negative)
    b.apply(s)
    b.on_stick(0.0, -6100.0)
    level = ctypes.c_int16.from_buffer_copy(dev.effects[0], Effect.u.offset).value
    direction = ctypes.c_uint16.from_buffer_copy(dev.effects[0], 4).value
    assert level == round(1000 * 0x7FFF / 1e4)
    assert direction == 0x8000  # pushes back (+y): the force comes from the front
    n = len(dev.uploads)
    b.on_stick(0.0, -6100.0)  # same position, same force: no upload
    assert len(dev.uploads) == n
    b.on_stick(0.0, -3000.0)  # back inside: zero force
    assert ctypes.c_int16.from_buffer_copy(dev.effects[0], Effect.u.offset).value == 0


def test_software_spring_on_both_axes(dev):
    """X channel and Y wall together give one constant force with the combined direction."""
    b = SoftwareSpring(dev, HapticsConfig())
    s = springs(v_d=0.0, lo=-W_MAX, hi=0.0)  # no forward, no left turn
    b.apply(s)
    # raw x negative = stick left = a left turn beyond the channel: pushed right (+x)
    b.on_stick(-2000.0, -2000.0)
    fx, fy = b.force()
    assert fx > 0 and fy > 0


def test_rumble_tracks_how_far_the_stick_is_past_the_wall(dev):
    """Rumble strength grows with penetration and is zero inside the allowed region."""
    d = FakeDevice(ff=(FF_RUMBLE,))
    try:
        b = RumbleCue(d, HapticsConfig())
        b.apply(springs(v_d=0.43))
        b.on_stick(0.0, 0.0)
        strong = ctypes.c_uint16.from_buffer_copy(d.effects[0], Effect.u.offset).value
        assert strong == 0
        b.on_stick(0.0, -10000.0)  # far past the wall at -5100
        strong = ctypes.c_uint16.from_buffer_copy(d.effects[0], Effect.u.offset).value
        assert strong == round(math.floor(32 * 4900 / 1e4) / 32 * 0xFFFF)
    finally:
        d.close()


def test_no_force_backend_accepts_everything():
    """The no-force backend keeps the latest springs for the console and sends nothing."""
    b = NoForce(None)
    b.start()
    b.apply(springs())
    b.on_stick(1.0, 2.0)
    b.close()
    assert b.springs == springs() and b.uploads == 0


@pytest.mark.hardware
@pytest.mark.skipif(
    not (Path("/dev/uinput").exists() and os.access("/dev/uinput", os.W_OK)),
    reason="needs writable /dev/uinput",
)
def test_real_uinput_device_is_chosen_as_spring():  # pragma: no cover - no uinput here
    """A virtual FF_SPRING device made with uinput is opened read-write and gets the spring backend."""
    from evdev import InputDevice, UInput, ecodes

    from rcs.input.evdev_device import is_writable

    ui = UInput(
        {ecodes.EV_FF: [ecodes.FF_SPRING, ecodes.FF_CONSTANT], ecodes.EV_KEY: [ecodes.BTN_TRIGGER]},
        name="turnover-guard-test",
        max_effects=4,
    )
    try:
        dev = InputDevice(ui.device.path)
        try:
            assert dev.ff_effects_count >= 1
            assert choose_backend(dev, HapticsConfig(), writable=is_writable(dev)).kind == "spring"
        finally:
            dev.close()
    finally:
        ui.close()
