"""mas.safety.cutoff: the measured-attitude cut-off (static limit and tip onset)."""

import math

import pytest

from mas.safety import AttitudeCutoff, CutoffConfig, EnvelopeReason, static_margin_g
from vehicle import VehicleParams

R = math.radians
P = VehicleParams()  # h 0.70: the static roll limit is atan(0.24 / 0.70) = 18.92 deg
ROLL_LIMIT = math.atan(P.track_width_m / 2 / P.cg_height_m)


def feed(c: AttitudeCutoff, rolls_deg: list[float], pitch_deg: float = 0.0, dt: float = 0.1):
    """Readings every ``dt``; returns the first trip and the time it came."""
    for k, r in enumerate(rolls_deg):
        trip = c.update(k * dt, R(r), R(pitch_deg), P)
        if trip is not None:
            return trip, k * dt
    return None, None


def test_static_margin_matches_the_levers():
    """On level ground the static margin is the roll lever (W/2)/h in g; zero at the limit."""
    assert static_margin_g(P, 0.0, 0.0) == pytest.approx(0.24 / 0.70)
    assert static_margin_g(P, ROLL_LIMIT, 0.0) == pytest.approx(0.0, abs=1e-12)
    assert static_margin_g(P.with_cg_height(0.25), 0.0, 0.0) == pytest.approx(0.96)


def test_past_a_static_limit_trips_and_latches():
    """A measured roll past the static limit trips CUTOFF_STATIC once; it stays tripped."""
    c = AttitudeCutoff(CutoffConfig())
    trip, _ = feed(c, [10.0, 10.0, 20.0])
    assert trip is not None and trip.reason is EnvelopeReason.CUTOFF_STATIC
    assert "static limit" in trip.text
    assert c.update(1.0, 0.0, 0.0, P) is None and c.tripped == trip


def test_steady_slope_below_the_limit_never_trips():
    """Standing or driving slowly on a slope inside the static limit does not trip."""
    c = AttitudeCutoff(CutoffConfig())
    assert feed(c, [15.0 + 0.1 * math.sin(k) for k in range(100)]) == (None, None)
    assert feed(AttitudeCutoff(CutoffConfig()), [0.0], pitch_deg=25.0) == (None, None)


def test_fast_roll_towards_the_limit_trips_before_it():
    """Roll rising at 30 deg/s towards the limit is tip onset: it trips before the limit."""
    c = AttitudeCutoff(CutoffConfig())
    trip, t = feed(c, [5.0 + 3.0 * k for k in range(10)])
    assert trip is not None and trip.reason is EnvelopeReason.CUTOFF_RATE
    assert t is not None and 5.0 + 30.0 * t < math.degrees(ROLL_LIMIT)


def test_slow_roll_trips_only_at_the_limit():
    """Roll rising at 10 deg/s (below the rate threshold) trips only once past the limit."""
    c = AttitudeCutoff(CutoffConfig())
    trip, t = feed(c, [5.0 + 1.0 * k for k in range(30)])
    assert trip is not None and trip.reason is EnvelopeReason.CUTOFF_STATIC
    assert t is not None and 5.0 + 10.0 * t > math.degrees(ROLL_LIMIT)


def test_fast_roll_away_from_the_limit_does_not_trip():
    """A fast roll back towards level (the margin growing) is not tip onset."""
    c = AttitudeCutoff(CutoffConfig())
    assert feed(c, [17.0 - 3.0 * k for k in range(6)]) == (None, None)
    assert math.degrees(abs(c.roll_rate_rad_s)) > 20.0


def test_gap_and_bad_readings_restart_the_rate():
    """A gap longer than max_gap_s, or a non-finite reading, restarts the rate estimate."""
    c = AttitudeCutoff(CutoffConfig())
    c.update(0.0, R(0.0), 0.0, P)
    c.update(0.1, R(3.0), 0.0, P)
    assert c.roll_rate_rad_s > 0
    c.update(2.0, R(17.0), 0.0, P)  # 14 deg in 1.9 s: too far apart to be a rate
    assert c.roll_rate_rad_s == 0.0
    c.update(2.1, math.nan, 0.0, P)
    assert c.roll_rate_rad_s == 0.0 and c.tripped is None


def test_clear_forgets_the_trip():
    """clear() forgets a trip; a level reading afterwards does not trip again."""
    c = AttitudeCutoff(CutoffConfig())
    feed(c, [25.0])
    c.clear()
    assert c.tripped is None and c.update(5.0, 0.0, 0.0, P) is None
