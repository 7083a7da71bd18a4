"""mas.safety.clamp: the command clamp in front of the real a_c ramp."""

import itertools
import math

import pytest

from mas.safety import EnvelopeConfig, EnvelopeReason
from tests.safety.helpers import A_C, DT, Drive, limits, rcs_ramp

GRACE = EnvelopeConfig().grace_s


def test_command_inside_passes_unchanged():
    """A command inside every bound reaches the ramp unchanged and is not an intervention."""
    d = Drive(v0=0.3)
    c = d.step(limits(v_ub=0.8), 0.5, 0.2)
    assert (c.v_mps, c.omega_rad_s, c.changed, c.reason) == (0.5, 0.2, False, EnvelopeReason.NONE)
    assert c.decel_mps2 == A_C  # flat terrain: braking is not limited


def test_held_command_is_braked_after_the_grace():
    """An unsupervised command that holds its speed above the bound passes for grace_s, then the
    envelope brakes it at the allowed rate down to the bound, with the bound's reason."""
    d = Drive(v0=0.8)
    lim = limits(v_ub=0.3)
    steps = [d.step(lim, 0.8) for _ in range(60)]
    n_grace = round(GRACE / DT)
    assert all(not c.changed for c in steps[: n_grace - 1])
    changed = [c for c in steps if c.changed]
    assert changed and all(c.reason is EnvelopeReason.HAZARD_STATIC for c in changed)
    outs = [v for v, _ in d.log]
    falls = [a - b for a, b in itertools.pairwise(outs)]
    assert max(falls) <= A_C * DT + 1e-9  # never harder than the ramp's rate
    assert outs[-1] == pytest.approx(0.3, abs=1e-9)  # at the bound, and held there
    assert steps[-1].report_v_mps == pytest.approx(0.3)


def test_rcs_ramp_down_is_not_clamped():
    """A command coming down at a_c in the RCS's half-cycle steps, as `full` sends it after the
    bound drops, is never changed even though it stays above the bound for a while."""
    d = Drive(v0=0.6)
    lim = limits(v_ub=0.15)  # e.g. the terrain just went stale: crawl
    for v_cmd in rcs_ramp(0.6, 0.15, A_C, 40):
        assert not d.step(lim, v_cmd).changed
    assert d.v == pytest.approx(0.15)


def test_output_never_rises_far_above_the_bound():
    """From below the bound, a command far above it lifts the output by less than
    brake * grace_s over the bound before the curve brings it back."""
    d = Drive(v0=0.2)
    lim = limits(v_ub=0.4)
    for _ in range(80):
        d.step(lim, 0.86)
    outs = [v for v, _ in d.log]
    assert max(outs) < 0.4 + A_C * GRACE
    assert outs[-1] == pytest.approx(0.4)


def test_hopping_in_and_out_cannot_creep_upwards():
    """A command alternating between inside and far above the bound does not restart the
    braking curve, so the output cannot ratchet above the bound."""
    d = Drive(v0=0.4)
    lim = limits(v_ub=0.4, acc=(-0.6, A_C))  # downhill: braking slower than accelerating
    for k in range(300):
        d.step(lim, 0.86 if (k // 2) % 2 else 0.4)
    outs = [v for v, _ in d.log]
    assert max(outs) < 0.4 + 0.6 * GRACE + 1e-9
    assert max(outs[-100:]) <= max(outs[:100]) + 1e-9  # bounded, not growing


def test_reverse_bound_is_mirrored():
    """Reversing faster than the reverse bound is braked to it, with the reverse reason."""
    d = Drive(v0=-0.4)
    lim = limits(v_lb=-0.15)
    steps = [d.step(lim, -0.4) for _ in range(40)]
    assert any(c.changed and c.reason is EnvelopeReason.REVERSE_CAP for c in steps)
    assert d.v == pytest.approx(-0.15)


def test_turn_rate_is_clamped_with_tolerance():
    """Omega outside the bounds is clipped to them (widened by omega_tolerance_dps)."""
    lim = limits(w=(-0.5, 0.2))
    c = Drive(v0=0.3).step(lim, 0.3, 0.6)
    assert c.omega_rad_s == pytest.approx(0.2) and c.changed and c.reason is EnvelopeReason.TURN
    wide = Drive(EnvelopeConfig(omega_tolerance_dps=5.0), v0=0.3).step(lim, 0.3, 0.6)
    assert wide.omega_rad_s == pytest.approx(0.2 + math.radians(5.0))
    assert not Drive(v0=0.3).step(lim, 0.3, -0.4).changed


def test_stop_on_a_steep_descent_is_pitch_safe():
    """An operator's abrupt stop where the pitch bound allows only 0.8 m/s^2 of braking is
    ramped at 0.8 (not a_c) and flagged as the envelope's braking."""
    d = Drive(v0=0.7)
    lim = limits(acc=(-0.8, A_C))
    steps = [d.step(lim, 0.0) for _ in range(60)]
    outs = [0.7] + [v for v, _ in d.log]
    assert max(a - b for a, b in itertools.pairwise(outs)) == pytest.approx(0.8 * DT)
    assert outs[-1] == 0.0
    assert all(c.decel_mps2 == pytest.approx(0.8) for c in steps)
    flagged = [c for c in steps if c.changed]
    assert flagged and all(c.reason is EnvelopeReason.BRAKE_PITCH for c in flagged)
    assert steps[0].changed and steps[0].report_v_mps == pytest.approx(0.7 - 0.8 * DT)


def test_stop_ramped_within_the_pitch_bound_is_not_flagged():
    """The same stop ramped by the RCS at the terrain's own braking bound is not an
    intervention; ramped at a_c it is, once the motors lag by more than a_c * grace_s."""
    d = Drive(v0=0.7)
    lim = limits(acc=(-0.8, A_C))
    assert not any(d.step(lim, v).changed for v in rcs_ramp(0.7, 0.0, 0.8, 60))
    d = Drive(v0=0.7)
    flags = [d.step(lim, v).changed for v in rcs_ramp(0.7, 0.0, A_C, 60)]
    assert not flags[0] and any(flags)


def test_acceleration_limited_by_the_pitch_bound():
    """Where a_ub allows 0.5 m/s^2 a sustained demand rises at 0.5 (after a first step of at
    most 0.5 * grace_s at a_c), and is flagged as the envelope's."""
    d = Drive(v0=0.0)
    lim = limits(acc=(-A_C, 0.5))
    steps = [d.step(lim, 0.8) for _ in range(30)]
    outs = [v for v, _ in d.log]
    assert outs[-1] <= 0.5 * DT * 30 + 0.5 * GRACE + 1e-9
    assert outs[-1] - outs[-11] == pytest.approx(0.5 * DT * 10)
    assert steps[-1].changed and steps[-1].reason is EnvelopeReason.ACCEL_PITCH


def test_rcs_ramp_within_the_acceleration_bound_passes():
    """The RCS ramping up at the terrain's bound in half-cycle steps is followed exactly."""
    d = Drive(v0=0.0)
    lim = limits(acc=(-A_C, 0.5))
    cmds = rcs_ramp(0.0, 0.8, 0.5, 40)
    assert not any(d.step(lim, v).changed for v in cmds)
    assert d.v == pytest.approx(cmds[-1])


def test_braking_never_below_min_brake():
    """However little braking the terrain allows, the ramp may still brake at min_brake_mps2."""
    c = Drive(v0=0.5).step(limits(acc=(-0.01, A_C)), 0.0)
    assert c.decel_mps2 == pytest.approx(EnvelopeConfig().min_brake_mps2)


def test_command_allowed_by_the_stock_analysis_passes():
    """A command the stock analysis allows (wider turn bound: it stops before a marginal
    sample the looser analysis drives past) is not changed; otherwise it is."""
    tight = limits(w=(-1.5, 0.1))
    stock = limits(v_ub=0.3, w=(-1.5, 0.5))
    c = Drive(v0=0.0).step(tight, 0.0, 0.3, lambda: stock)
    assert not c.changed and c.omega_rad_s == pytest.approx(0.3)
    c = Drive(v0=0.0).step(tight, 0.0, 0.7, lambda: stock)
    assert c.changed and c.omega_rad_s == pytest.approx(0.1)


def test_stock_analysis_only_consulted_when_binding():
    """The second analysis is not computed for a command the first one lets through."""
    calls = []

    def alt():
        calls.append(1)
        return limits()

    Drive(v0=0.2).step(limits(), 0.3, 0.0, alt)
    assert not calls
