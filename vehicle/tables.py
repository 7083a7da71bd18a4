"""The paper's control strategies as written (Table 2, Table 3, eq 29) on one attitude.

Used by the ``paper`` supervisor mode (on the MAS's single D_tr sample) and the ``inclinometer``
mode (on the measured attitude: the proprioceptive prior art). No margins, no latency, no memory
and eq 29's forward-only divisor min(v + dv, v_max), exactly as the paper has them: these modes
exist to be compared with ``full`` (vehicle/limits.py), not to be safe.
"""

from __future__ import annotations

from vehicle.limits import Constraint, Limits, Reason
from vehicle.params import VehicleParams
from vehicle.prediction import SampleFlag, TerrainPrediction, TerrainSample
from vehicle.stability import PitchAction, RollRegion, bounds_at


def paper_sample(p: VehicleParams, terrain: TerrainPrediction | None) -> TerrainSample | None:
    """The sample the paper evaluates: the one ahead nearest to D_tr (a paper-mode MAS sends one)."""
    if terrain is None:
        return None
    best: TerrainSample | None = None
    for s in terrain.samples:
        if s.distance_m < 0.0 or s.flags & SampleFlag.BEHIND:
            continue
        if best is None or abs(s.distance_m - p.d_tr_m) < abs(best.distance_m - p.d_tr_m):
            best = s
    return best


def table_limits(p: VehicleParams, sample: TerrainSample | None, v_mps: float) -> Limits:
    """Table 2 and Table 3 on one attitude, eq 29 with the divisor min(sqrt(v^2 + 2 a_c D_tr), v_max).

    Table 2: stop -> v_d = 0, hold -> v_d = the current v, free -> v_max. Table 3: B1 caps omega
    above by omega_ub, B2 below by omega_lb, C1/C2 stop (v_d = 0). The omega interval is
    [max(omega_lb, -omega_max), min(omega_ub, omega_max)] and may be empty in C1/C2, as in eq 31-32.
    With no sample the paper has nothing to restrict.
    """
    w_max = p.omega_max_rad_s
    a_c = p.a_c_mps2
    if sample is None:
        return Limits(-p.v_rev_max_mps, p.v_max_mps, -w_max, w_max, -a_c, a_c)
    # The paper's divisor is always positive: it never flips the interval when reversing.
    b = bounds_at(p, sample.roll_rad, sample.pitch_rad, abs(v_mps))
    reason = Reason(
        Constraint.FREE, sample, sample.distance_m, b.pitch_case, b.roll_region
    )  # the classification is reported even when nothing binds
    v_d = p.v_max_mps
    if b.pitch_action is PitchAction.STOP:
        v_d, reason = 0.0, _with(reason, Constraint.HAZARD, "table2")
    elif b.pitch_action is PitchAction.HOLD:
        v_d, reason = min(p.v_max_mps, max(0.0, v_mps)), _with(reason, Constraint.HOLD, "")
    if b.roll_region in (RollRegion.C1, RollRegion.C2):
        v_d = 0.0
        if reason.constraint is not Constraint.HAZARD:
            reason = _with(reason, Constraint.HAZARD, "table3")
    w_lb, w_ub = -w_max, w_max
    lb_reason = ub_reason = _with(reason, Constraint.FREE, "")
    if b.omega_ub_rad_s < w_max:
        w_ub, ub_reason = b.omega_ub_rad_s, _with(reason, Constraint.ROLL, "")
    if b.omega_lb_rad_s > -w_max:
        w_lb, lb_reason = b.omega_lb_rad_s, _with(reason, Constraint.ROLL, "")
    return Limits(-p.v_rev_max_mps, v_d, w_lb, w_ub, -a_c, a_c, reason, _FREE, lb_reason, ub_reason)


_FREE = Reason(Constraint.FREE)


def _with(r: Reason, constraint: Constraint, nogo: str) -> Reason:
    return Reason(constraint, r.sample, r.distance_m, r.pitch_case, r.roll_region, nogo)
