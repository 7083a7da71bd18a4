"""Device frame to {B}: the sign convention, arbitrary mounts and zero offsets."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from mas.inclinometer.attitude import DeviceAttitude
from mas.inclinometer.gx1 import Gx1Parser
from mas.inclinometer.mount import Mount, MountConfig

angle = st.floats(-0.6, 0.6)


def test_worked_example_in_body_frame():
    """Before any mount rotation roll_B = roll_dev and pitch_B = -pitch_dev: pitch +4.999 in {B}."""
    (s,) = Gx1Parser().feed(bytes.fromhex("0e071cfc72400004d2486e"))
    roll, pitch = Mount().to_body(s)
    assert round(math.degrees(roll), 3) == 9.998
    assert round(math.degrees(pitch), 3) == 4.999


def test_device_mounted_backwards_flips_roll_and_pitch():
    """A device facing backwards (yaw 180) reads the vehicle's pitch and roll negated."""
    m = Mount(MountConfig(yaw_deg=180.0))
    dev = DeviceAttitude(math.radians(-3.0), math.radians(7.0), 0.0)  # device frame
    roll, pitch = m.to_body(dev)
    assert math.degrees(roll) == pytest.approx(3.0, abs=1e-9)
    assert math.degrees(pitch) == pytest.approx(7.0, abs=1e-9)


def test_zero_offsets_are_subtracted():
    """Offsets read on level ground are removed from every reading."""
    m = Mount(MountConfig(roll_offset_deg=1.0, pitch_offset_deg=-2.0))
    roll, pitch = m.to_body(DeviceAttitude(math.radians(1.0), math.radians(2.0), 0.0))
    assert abs(roll) < 1e-12 and abs(pitch) < 1e-12


@settings(max_examples=80, deadline=None)
@given(angle, angle, st.floats(-3, 3), angle, angle, st.floats(-3.1, 3.1))
def test_to_device_and_back_is_the_identity(r, p, y, mr, mp, my):
    """For any mount, what the device reports for a vehicle attitude maps back to it."""
    m = Mount(
        MountConfig(roll_deg=math.degrees(mr), pitch_deg=math.degrees(mp), yaw_deg=math.degrees(my))
    )
    back = m.to_body(m.to_device(r, p, y))
    assert abs(back[0] - r) < 1e-9 and abs(back[1] - p) < 1e-9
