"""mas.safety.guard: the envelope MasCore calls: bounds from the MAS's prediction, reports."""

import math

import pytest

from mas.safety import EnvelopeReason, SafetyEnvelope
from vehicle import VehicleParams
from vehicle.prediction import SampleFlag, TerrainPrediction, TerrainSample, TerrainStatus

R = math.radians
P = VehicleParams()


def prediction(hazard_m: float = 1.0, *, current=(0.0, 0.0), reach_m: float = 1.3):
    """A good terrain model's output: level ground, a static no-go sample (roll 30 deg) at
    ``hazard_m``, sensed up to ``reach_m``."""
    samples = [
        TerrainSample(0.0, current[0], current[1], SampleFlag.CURRENT),
        TerrainSample(0.3, 0.0, 0.0),
    ]
    if hazard_m < reach_m:
        samples.append(TerrainSample(hazard_m, R(30.0), 0.0))
    return TerrainPrediction(TerrainStatus.OK, tuple(samples), reach_m, reach_m, 0.5)


def envelope_at(now: float = 0.0, v: float = 0.5, **kw) -> SafetyEnvelope:
    env = SafetyEnvelope(P)
    env.sense(now, prediction(**kw), v, (0.0, 0.0), P.cg_height_m)
    return env


def test_no_prediction_yet_allows_no_motion():
    """Before the first cycle nothing is known: every forward command is braked to zero."""
    env = SafetyEnvelope(P)
    lim = env.bounds(0.0, 0.5)
    assert lim.v_ub_mps == 0.0 and lim.v_lb_mps == 0.0


def test_bounds_stop_before_the_hazard_and_tighten_with_age():
    """The speed bound stops short of the no-go sample, and tightens as the prediction ages
    (the robot has come closer); steps within one age slot share one computation."""
    env = envelope_at(hazard_m=0.4)
    fresh = env.bounds(0.0, 0.5).v_ub_mps
    later = env.bounds(0.08, 0.5).v_ub_mps
    assert 0.0 < later < fresh < P.v_max_mps
    assert env.bounds(0.06, 0.5) is env.bounds(0.09, 0.5)
    assert env.bounds(0.0, 0.5).v_reason.nogo == "static"


def test_cycle_report_counts_cycles_with_a_change():
    """A cycle in which a command was changed reports it once (reason, clamped v); the next
    quiet cycle reports nothing. active_s sums the changed motor steps."""
    env = envelope_at(hazard_m=0.3, v=0.8)
    steps = [env.motor(0.02 * k, 0.02, 0.86, 0.0, 0.86) for k in range(12)]
    assert any(c.changed for c in steps)
    rep = env.take_cycle_report()
    assert rep.active and rep.reason is EnvelopeReason.HAZARD_STATIC
    assert rep.v_mps < 0.86
    assert env.stats.interventions == 1
    assert env.stats.active_s == pytest.approx(0.02 * sum(c.changed for c in steps))
    assert env.stats.by_reason == {"hazard_static": sum(c.changed for c in steps)}
    env.sense(0.1, prediction(hazard_m=5.0), 0.3, (0.0, 0.0), P.cg_height_m)
    env.idle()
    env.motor(0.1, 0.02, 0.3, 0.0, 0.3)
    assert not env.take_cycle_report().active and env.stats.interventions == 1


def test_episodes_count_runs_of_changed_steps():
    """Two separate runs of changed steps are two episodes."""
    env = envelope_at(hazard_m=0.3, v=0.8)
    for k in range(12):
        env.motor(0.02 * k, 0.02, 0.86, 0.0, 0.86)
    env.motor(0.24, 0.02, 0.0, 0.0, 0.5)  # inside: the run ends
    for k in range(3):
        env.motor(0.26 + 0.02 * k, 0.02, 0.86, 0.0, 0.5)
    assert env.stats.episodes == 2


def test_cutoff_trip_reported_every_cycle():
    """A cut-off trip is returned once by sense() and reported in every packet after."""
    env = SafetyEnvelope(P)
    assert env.sense(0.0, prediction(current=(R(25.0), 0.0)), 0.0, (R(25.0), 0.0), 0.7)
    assert env.stats.cutoffs == 1
    for _ in range(3):
        rep = env.take_cycle_report()
        assert rep.active and rep.reason is EnvelopeReason.CUTOFF_STATIC and rep.v_mps == 0.0
    assert env.sense(0.1, prediction(), 0.0, (R(25.0), 0.0), 0.7) is None  # latched, once


def test_compensated_attitude_from_the_prediction():
    """The cut-off reads the terrain model's compensated CURRENT attitude, not the raw one
    (braking makes the raw reading nose-down by several degrees)."""
    env = SafetyEnvelope(P)
    raw = (0.0, R(30.0))  # would be past the pitch limit
    assert env.sense(0.0, prediction(current=(0.0, R(5.0))), 0.5, raw, 0.7) is None
    # no inclinometer reading this cycle: no cut-off decision at all
    assert env.sense(0.1, prediction(current=(R(40.0), 0.0)), 0.5, None, 0.7) is None


def test_live_cg_height_changes_the_bounds():
    """A higher CG (payload) makes the same side slope a hazard sooner."""
    pred = TerrainPrediction(
        TerrainStatus.OK,
        (TerrainSample(0.0, 0.0, 0.0, SampleFlag.CURRENT), TerrainSample(0.3, R(15.0), 0.0)),
        1.3,
        1.3,
        0.5,
    )
    low, high = SafetyEnvelope(P), SafetyEnvelope(P)
    low.sense(0.0, pred, 0.5, (0.0, 0.0), 0.4)
    high.sense(0.0, pred, 0.5, (0.0, 0.0), 0.9)
    assert high.bounds(0.0, 0.5).v_ub_mps < low.bounds(0.0, 0.5).v_ub_mps


def test_non_finite_prediction_allows_no_motion():
    """A prediction carrying NaN (a broken terrain model) is treated as a fault: stop."""
    env = SafetyEnvelope(P)
    bad = TerrainPrediction(
        TerrainStatus.OK,
        (TerrainSample(0.0, 0.0, 0.0, SampleFlag.CURRENT), TerrainSample(0.5, math.nan, 0.0)),
        1.3,
        1.3,
        0.5,
    )
    env.sense(0.0, bad, 0.5, (0.0, 0.0), 0.7)
    for k in range(30):
        c = env.motor(0.02 * k, 0.02, 0.5, 0.2, 0.5)
    assert env.limits is not None and env.limits.v_ub_mps == 0.0
    assert c.changed and c.v_mps < 0.5 and c.reason is EnvelopeReason.TERRAIN_FAULT


def test_nan_bounds_never_pass_a_command(monkeypatch):
    """If the shared bounds ever came out NaN, the command is braked to a stop, not passed."""
    import mas.safety.guard as guard

    env = envelope_at(hazard_m=5.0)
    nan_lim = env.bounds(0.0, 0.5)._replace(v_ub_mps=math.nan)
    monkeypatch.setattr(guard, "envelope", lambda *a: nan_lim)
    env.sense(0.1, prediction(hazard_m=5.0), 0.5, (0.0, 0.0), 0.7)
    for k in range(20):
        c = env.motor(0.1 + 0.02 * k, 0.02, 0.5, 0.3, 0.5)
    assert c.changed and c.v_mps < 0.5 and c.omega_rad_s == 0.0
