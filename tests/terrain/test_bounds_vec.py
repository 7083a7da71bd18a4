"""The vectorised bounds and classes equal vehicle.stability's scalar reference."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from mas.terrain.bounds_vec import bounds_arrays, stop_classes
from vehicle import PitchAction, RollRegion, VehicleParams, bounds_at, margins


@settings(max_examples=150, deadline=None)
@given(
    st.floats(-0.8, 0.8),
    st.floats(-0.8, 0.8),
    st.floats(-0.43, 0.86),
    st.floats(0.01, 2.0),  # d = v = 0 divides by zero in the reference (s = 0)
    st.floats(0.2, 1.2),
)
def test_matches_scalar_reference(roll, pitch, v, d, h):
    """Every bound, the static margin and the stop classes agree with vehicle.stability."""
    p = VehicleParams().with_cg_height(h)
    ref = bounds_at(p, roll, pitch, v, d)
    got = bounds_arrays(p, np.array([roll]), np.array([pitch]), v, np.array([d]))
    for name in ("a_lb", "a_ub", "vw_lb", "vw_ub"):
        assert math.isclose(float(getattr(got, name)[0]), getattr(ref, name), abs_tol=1e-12)
    assert math.isclose(float(got.omega_lb[0]), ref.omega_lb_rad_s, abs_tol=1e-12)
    assert math.isclose(float(got.omega_ub[0]), ref.omega_ub_rad_s, abs_tol=1e-12)
    m = margins(p, roll, pitch, 0.0, 0.0).minimum
    assert math.isclose(float(got.static_margin()[0]), m, abs_tol=1e-12)
    c = stop_classes(p, got)
    stop_pitch = bool(c.absolute[0] or c.must_decelerate[0] or c.potential_ccw[0])
    assert stop_pitch == (ref.pitch_action == PitchAction.STOP)
    assert bool(c.hold[0]) == (ref.pitch_action == PitchAction.HOLD)
    assert bool(c.c1[0]) == (ref.roll_region == RollRegion.C1)
    assert bool(c.c2[0]) == (ref.roll_region == RollRegion.C2)
    assert bool(c.nogo[0]) == ref.static_nogo
