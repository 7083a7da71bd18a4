"""Shared helpers for the envelope tests: Limits to order, and the real ramp driven by a clamp."""

from __future__ import annotations

import math
from collections.abc import Callable

from mas.motors.kinematics import TwistLimiter
from mas.safety import Clamp, CommandClamp, EnvelopeConfig
from vehicle import VehicleParams
from vehicle.limits import Constraint, Limits, Reason

P = VehicleParams()
A_C = P.a_c_mps2
W_MAX = P.omega_max_rad_s
DT = 0.02
HAZARD = Reason(Constraint.HAZARD, distance_m=0.6, nogo="static")
REVERSE_CAP = Reason(Constraint.REVERSE_CAP)
ROLL = Reason(Constraint.ROLL, distance_m=0.4)


def limits(
    v_ub: float = P.v_max_mps,
    v_lb: float = -P.v_rev_max_mps,
    *,
    w: tuple[float, float] = (-W_MAX, W_MAX),
    acc: tuple[float, float] = (-A_C, A_C),
) -> Limits:
    """Envelope limits as vehicle.limits.envelope returns them, with the rules' reasons."""
    return Limits(
        v_lb,
        v_ub,
        w[0],
        w[1],
        acc[0],
        acc[1],
        HAZARD,
        REVERSE_CAP,
        ROLL,
        ROLL,
    )


class Drive:
    """A CommandClamp in front of the MAS's real a_c ramp, stepped at the motor period."""

    def __init__(self, cfg: EnvelopeConfig | None = None, v0: float = 0.0) -> None:
        self.clamp = CommandClamp(cfg or EnvelopeConfig())
        self.ramp = TwistLimiter(A_C, A_C)
        self.ramp.reset(v0)
        self.log: list[tuple[float, Clamp]] = []  # (output after the step, clamp)

    def step(
        self,
        lim: Limits,
        v_cmd: float,
        w_cmd: float = 0.0,
        alternative: Callable[[], Limits] | None = None,
    ) -> Clamp:
        c = self.clamp.apply(P, lim, DT, v_cmd, w_cmd, self.ramp.v_mps, alternative)
        v, _ = self.ramp.step(c.v_mps, c.omega_rad_s, DT, c.decel_mps2)
        self.log.append((v, c))
        return c

    @property
    def v(self) -> float:
        return self.ramp.v_mps


def rcs_ramp(v_from: float, v_to: float, rate: float, steps: int) -> list[float]:
    """A command stream as the RCS sends it, one value per motor step: a new command every
    T_s/2 = 0.05 s, each ``rate * 0.05`` closer to ``v_to``, held in between."""
    out, v, last = [], v_from, -1
    for k in range(steps):
        slot = math.floor(k * DT / 0.05 + 1e-9)
        if slot != last:
            last = slot
            step = rate * 0.05
            v = v_to if abs(v_to - v) <= step else v + math.copysign(step, v_to - v)
        out.append(v)
    return out
