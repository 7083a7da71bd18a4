"""Sample selection keeps every binding constraint (the supervisor reads each sample as a
constraint at its distance)."""

import math

import numpy as np
import numpy.typing as npt
from hypothesis import given, settings
from hypothesis import strategies as st

from mas.terrain.bounds_vec import bounds_arrays, stop_classes
from mas.terrain.selection import select_samples
from vehicle.params import VehicleParams
from vehicle.prediction import MAX_SAMPLES, SampleFlag, TerrainSample

P = VehicleParams()
FloatArray = npt.NDArray[np.float64]
CURRENT = TerrainSample(0.0, 0.0, 0.0, SampleFlag.CURRENT)


def _binding(
    dist: FloatArray, roll: FloatArray, pitch: FloatArray, v: float, reach: float
) -> tuple[float, float, float, float, float]:
    """The constraints a supervisor derives ahead: nearest stop, and the extreme bounds over
    what it can reach before that stop or the first unknown pose."""
    fwd = (dist > 0) & np.isfinite(roll)
    d, r, p = dist[fwd], roll[fwd], pitch[fwd]
    b = bounds_arrays(P, r, p, abs(v), d)
    stop = stop_classes(P, b).any_stop()
    d_stop = float(d[stop].min()) if stop.any() else math.inf
    reach_d = min(reach, d_stop)
    ok = d <= reach_d + 1e-9
    return (
        d_stop,
        float(b.a_lb[ok].max(initial=-math.inf)),
        float(b.a_ub[ok].min(initial=math.inf)),
        float(b.omega_lb[ok].max(initial=-math.inf)),
        float(b.omega_ub[ok].min(initial=math.inf)),
    )


@settings(max_examples=120, deadline=None)
@given(
    st.integers(3, 30),
    st.integers(0, 10_000),
    st.floats(0.0, 0.86),
    st.floats(0.0, 0.4),
)
def test_selected_samples_keep_every_binding_constraint(n, seed, v, hazard):
    """Whatever the corridor, the 8 selected samples give the same nearest stop and the same
    extreme bounds over the reachable part as the full corridor."""
    rng = np.random.default_rng(seed)
    dist = np.concatenate((np.arange(1, n + 1) * 0.05, -np.arange(1, 6) * 0.2))
    roll = rng.normal(0, hazard, dist.size)
    pitch = rng.normal(0, hazard, dist.size)
    roll[rng.random(dist.size) < 0.1] = np.nan  # a few unknown poses
    pitch[np.isnan(roll)] = np.nan
    flags = np.where(dist < 0, int(SampleFlag.BEHIND), 0)
    known_ahead = np.isfinite(roll[:n])
    first_unknown = int(np.argmin(known_ahead)) if not known_ahead.all() else n
    reach = float(dist[first_unknown - 1]) if first_unknown > 0 else 0.0
    samples = select_samples(
        P,
        CURRENT,
        dist,
        roll,
        pitch_rad=pitch,
        flags=flags,
        v_mps=v,
        reverse=False,
        reach_ahead_m=reach,
        reach_behind_m=1.0,
    )
    assert samples[0] is CURRENT and len(samples) <= MAX_SAMPLES
    sd = np.array([s.distance_m for s in samples[1:]])
    sr = np.array([s.roll_rad for s in samples[1:]])
    sp = np.array([s.pitch_rad for s in samples[1:]])
    full = _binding(dist, roll, pitch, v, reach)
    picked = _binding(sd, sr, sp, v, reach) if sd.size else (math.inf,) * 5
    assert picked[0] == full[0]  # the nearest stop
    assert np.allclose(picked[1:], full[1:])  # the extreme bounds before it
    assert list(sd) == sorted(sd)


def test_distances_flags_and_values_are_passed_through():
    """Each chosen sample carries its own distance, attitude and flags."""
    dist = np.array([0.0, 0.05, 0.10, -0.2])
    roll = np.array([0.0, 0.3, 0.0, 0.0])
    pitch = np.zeros(4)
    flags = np.array([1, 2, 0, 4])
    out = select_samples(
        P,
        CURRENT,
        dist,
        roll,
        pitch_rad=pitch,
        flags=flags,
        v_mps=0.3,
        reverse=False,
        reach_ahead_m=0.1,
        reach_behind_m=0.2,
    )
    by_d = {s.distance_m: s for s in out}
    assert by_d[0.05].roll_rad == 0.3 and by_d[0.05].flags == SampleFlag.REMEMBERED
    assert by_d[-0.2].flags == SampleFlag.BEHIND
