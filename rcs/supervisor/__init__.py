"""Turnover-prevention supervisor (sans-IO): V_cmd + terrain prediction + state -> V_d.

sup = Supervisor(Mode.FULL, VehicleParams(), SupervisorConfig())
decision = sup.step(now, Intent(v, omega), prediction, Measured(...))
send(decision.v_mps, decision.omega_rad_s)
"""

from rcs.supervisor.config import MODES, Mode, SupervisorConfig
from rcs.supervisor.core import Supervisor
from rcs.supervisor.decision import Decision, StopKind, events
from rcs.supervisor.inputs import Intent, Measured, check_inputs

__all__ = [
    "MODES",
    "Decision",
    "Intent",
    "Measured",
    "Mode",
    "StopKind",
    "Supervisor",
    "SupervisorConfig",
    "check_inputs",
    "events",
]
