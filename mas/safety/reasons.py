"""Why the robot-side envelope changed a command: the reason codes of ``Telemetry.envelope``.

The codes are part of the wire protocol (``protocol.messages.Envelope.reason``, one byte): never
renumber them, only add. docs/envelope.md lists them for the console.
"""

from __future__ import annotations

from enum import IntEnum

from vehicle.limits import Constraint, Reason


class EnvelopeReason(IntEnum):
    NONE = 0  # no intervention
    HAZARD_STATIC = 1  # stopping before terrain where standing still tips over (turning-only)
    HAZARD_PITCH = 2  # stopping before Table 2 "stop" terrain (potential CCW: cannot brake there)
    HAZARD_ROLL = 3  # stopping before Table 3 C1/C2 terrain
    HOLD = 4  # Table 2 potential CW nearby: no acceleration beyond the current speed
    TURN = 5  # omega outside a sample's eq 29 bound (Table 3 B1/B2)
    UNKNOWN_TERRAIN = 6  # stopping before terrain never sensed
    CRAWL = 7  # the terrain prediction is unknown or stale: crawl speed
    REVERSE_CAP = 8  # reversing faster than the known terrain behind allows
    TERRAIN_FAULT = 9  # a sensor fault: no motion allowed
    VEHICLE_LIMIT = 10  # beyond v_max / v_rev_max / omega_max
    ACCEL_PITCH = 11  # acceleration limited by the pitch bound (a_ub; a_lb in reverse)
    BRAKE_PITCH = 12  # braking limited by the pitch bound: a gentler stop than commanded
    CUTOFF_STATIC = 20  # measured attitude past a static limit: motors stopped, latched
    CUTOFF_RATE = 21  # measured roll/pitch rate shows tip onset: motors stopped, latched

    @property
    def label(self) -> str:
        return _LABELS[self]


_LABELS = {r: r.name.lower() for r in EnvelopeReason}
_CONSTRAINT = {
    Constraint.FREE: EnvelopeReason.VEHICLE_LIMIT,
    Constraint.HOLD: EnvelopeReason.HOLD,
    Constraint.ROLL: EnvelopeReason.TURN,
    Constraint.UNKNOWN: EnvelopeReason.UNKNOWN_TERRAIN,
    Constraint.CRAWL: EnvelopeReason.CRAWL,
    Constraint.REVERSE_CAP: EnvelopeReason.REVERSE_CAP,
    Constraint.TERRAIN_FAULT: EnvelopeReason.TERRAIN_FAULT,
}
_NOGO = {
    "static": EnvelopeReason.HAZARD_STATIC,
    "table2": EnvelopeReason.HAZARD_PITCH,
    "table3": EnvelopeReason.HAZARD_ROLL,
}


def reason_code(reason: Reason) -> EnvelopeReason:
    """The wire code for a vehicle.limits reason (which rule set the bound)."""
    if reason.constraint is Constraint.HAZARD:
        return _NOGO.get(reason.nogo, EnvelopeReason.HAZARD_STATIC)
    return _CONSTRAINT[reason.constraint]
