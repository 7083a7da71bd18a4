"""The envelope inside MasCore: commands over the real link clamped, reported, and cut off."""

import itertools
import math

import pytest

from mas.command_gate import Latch
from mas.safety import EnvelopeReason
from protocol.messages import FaultFlag
from tests.safety.loop import DT_M, Loop

R = math.radians


def test_unsupervised_command_stopped_before_the_hazard():
    """`none` at full speed towards a no-go side slope: with the envelope the robot stops
    before it, and the terrain packets say why; with --unsafe it drives onto it."""
    safe = Loop(mode="none", hazard_x_m=2.0)
    safe.run(6.0, 0.86)
    assert safe.x_m < 2.0 and abs(safe.v_mps) < 1e-6
    flagged = [p for p in safe.packets if p.faults & FaultFlag.ENVELOPE_ACTIVE]
    assert flagged and flagged[-1].envelope.reason == EnvelopeReason.HAZARD_STATIC
    assert min(p.envelope.v_mps for p in flagged) < 0.86
    assert safe.mas.stats.envelope_interventions == len(flagged)
    assert safe.mas.stats.envelope_active_s > 0 and not safe.mas.unsafe

    unsafe = Loop(mode="none", envelope=False, hazard_x_m=2.0)
    unsafe.run(6.0, 0.86)
    assert unsafe.mas.unsafe and unsafe.x_m > 2.5
    assert not any(p.faults & FaultFlag.ENVELOPE_ACTIVE for p in unsafe.packets)
    assert unsafe.mas.stats.envelope_interventions == 0


def test_full_rcs_is_not_clamped():
    """The RCS's own `full` supervisor on the same terrain stops before the hazard by itself:
    the envelope never changes its commands."""
    loop = Loop(mode="full", hazard_x_m=2.0)
    loop.run(6.0, 0.86)
    assert loop.x_m < 2.0 and loop.x_m > 1.0
    assert loop.mas.stats.envelope_interventions == 0
    assert not any(p.faults & FaultFlag.ENVELOPE_ACTIVE for p in loop.packets)


def test_attitude_past_the_static_limit_cuts_the_motors():
    """A measured roll past the static limit latches a local fault: the motors stop and stay
    stopped, and every packet reports the cut-off."""
    loop = Loop(mode="none", hazard_x_m=50.0)
    loop.run(1.5, 0.5)
    assert loop.v_mps > 0.3
    loop.attitude = (R(24.0), 0.0)
    loop.run(1.5, 0.5)
    assert loop.mas.gate.latch is Latch.FAULT and "cut-off" in loop.mas.gate.fault_reason
    assert loop.v_mps == 0.0
    assert loop.packets[-1].envelope.reason == EnvelopeReason.CUTOFF_STATIC
    assert loop.packets[-1].faults & FaultFlag.ENVELOPE_ACTIVE
    loop.attitude = (0.0, 0.0)  # back on level ground: still latched (no restart by itself)
    loop.run(1.0, 0.5)
    assert loop.v_mps == 0.0 and loop.mas.gate.latch is Latch.FAULT


def test_unsafe_has_no_cutoff():
    """With the envelope off the cut-off does not run either."""
    loop = Loop(mode="none", envelope=False, hazard_x_m=50.0, attitude=(R(24.0), 0.0))
    loop.run(1.5, 0.5)
    assert loop.mas.gate.latch is None and loop.v_mps == pytest.approx(0.5)


def test_operator_stop_on_a_steep_descent_brakes_within_the_pitch_bound():
    """On a 20 deg descent (h 0.70, braking allowed about 1.05 m/s^2) the operator's stop is
    ramped within the pitch bound; without the envelope the MAS brakes at a_c and pitches over."""

    def max_decel(envelope: bool) -> float:
        loop = Loop(mode="none", envelope=envelope, hazard_x_m=50.0)
        loop.run(1.0, 0.6)
        loop.attitude = (0.0, R(20.0))
        loop.run(0.3, 0.6)
        start = len(loop.outputs)
        loop.run(1.5, 0.0)
        vs = [v for _, v, _ in loop.outputs[start - 1 :]]
        assert vs[-1] == pytest.approx(0.0)
        return max(a - b for a, b in itertools.pairwise(vs)) / DT_M

    assert max_decel(True) < 1.1
    assert max_decel(False) == pytest.approx(1.5)
