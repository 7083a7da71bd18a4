"""The robot-side safety envelope (issue 9): a second, independent layer on the MAS.

Every command the MAS receives is clamped, every motor step, to bounds the MAS computes itself
from its own terrain model and inclinometer with the shared vehicle model
(``vehicle.limits.envelope``, the RCS ``full`` supervisor's function) and the live CG height;
a measured-attitude cut-off stops the motors (latched) when the robot is already past a static
limit or tipping. Off only with ``mas run --unsafe`` (``MasCore(..., envelope=False)``).
Sans-IO: nothing here reads a clock or touches a device. See docs/envelope.md.
"""

from mas.safety.clamp import CHANGE_OMEGA_RAD_S, CHANGE_V_MPS, Clamp, CommandClamp
from mas.safety.config import CutoffConfig, EnvelopeConfig
from mas.safety.cutoff import AttitudeCutoff, Trip, static_margin_g
from mas.safety.guard import CycleReport, EnvelopeStats, SafetyEnvelope
from mas.safety.reasons import EnvelopeReason, reason_code

__all__ = [
    "CHANGE_OMEGA_RAD_S",
    "CHANGE_V_MPS",
    "AttitudeCutoff",
    "Clamp",
    "CommandClamp",
    "CutoffConfig",
    "CycleReport",
    "EnvelopeConfig",
    "EnvelopeReason",
    "EnvelopeStats",
    "SafetyEnvelope",
    "Trip",
    "reason_code",
    "static_margin_g",
]
