"""The ground-truth driver: a scenario driven open-loop with the ``none`` behaviour.

Until the virtual-time runner drives the real MAS and RCS cores, this is how a scenario's truth
is established: the operator script -> clipped to v_max / omega_max -> the a_c ramp of the
trapezoidal profile (±a_c·T_s per cycle) -> the vehicle simulation -> the referee. It is what
`none` does with no sensing, no link and no latency, so a turnover here is a turnover the
hazard really causes. Faults are listed in the record but act on nothing: they concern the MAS
and the link, which are not in this loop.

The joystick columns of the record use the linear position-to-velocity matcher (full stick =
v_max, omega_max) and the spring parameters of eq 30-32 for the free bounds `none` implies
(v_d = v_max, omega in ±omega_max); the virtual-time runner records the RCS's own values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from sim.record import CycleRow, RecordBuilder, RunRecord
from sim.report import RunOutcome, build_report, differs_from_none
from sim.scenario import Scenario
from sim.world import SimWorld

DX_FULL = 10_000.0  # DirectX axis and condition range
DEADBAND_V = 100.0  # Table 4: the v axis deadband


@dataclass(frozen=True)
class DriveResult:
    report: dict[str, Any]
    record: RunRecord
    outcome: RunOutcome


def _dx(value: float, full: float) -> float:
    return max(-DX_FULL, min(DX_FULL, DX_FULL * value / full))


def drive(scenario: Scenario, *, cycle_period_s: float = 0.1) -> DriveResult:
    """Run ``scenario`` with the ``none`` behaviour; never raises on what happens to the vehicle."""
    p = scenario.vehicle
    world = SimWorld(scenario, render=False)
    dt = scenario.motor.step_s
    steps_per_cycle = max(1, round(cycle_period_s / dt))
    period = steps_per_cycle * dt
    n_cycles = max(1, math.ceil(scenario.duration_s / period - 1e-9))
    w_max = p.omega_max_rad_s
    builder = RecordBuilder(
        scenario=scenario.name,
        supervisor="none",
        runner="ground-truth",
        cycle_period_s=period,
        seed=scenario.seed,
        cg_height_m=p.cg_height_m,
        d_tr_m=p.d_tr_m,
    )
    v_prev = 0.0
    interrupted = False
    try:
        for k in range(n_cycles):
            t = k * period
            st = world.state
            op = world.operator()
            held = op is not None and op.deadman
            v_int = op.v_mps if op is not None and held else 0.0
            w_int = math.radians(op.omega_dps) if op is not None and held else 0.0
            v_lim = min(max(v_int, -p.v_rev_max_mps), p.v_max_mps)
            w_out = min(max(w_int, -w_max), w_max)
            dv = p.a_c_mps2 * period
            v_out = min(max(v_lim, v_prev - dv), v_prev + dv)
            tilt = world.inclinometer()
            roll_i, pitch_i = tilt if tilt is not None else (math.nan, math.nan)
            faults = world.faults()
            ahead_roll, ahead_pitch = world.truth_ahead()
            judged = world.drive(v_out, w_out, min(period, scenario.duration_s - t))
            w = judged.worst
            builder.append(
                CycleRow(
                    t_s=t,
                    x_m=st.x_m,
                    y_m=st.y_m,
                    yaw_rad=st.yaw_rad,
                    z_m=st.z_m,
                    roll_rad=st.roll_rad,
                    pitch_rad=st.pitch_rad,
                    v_mps=st.v_mps,
                    omega_rad_s=st.omega_rad_s,
                    a_mps2=st.a_mps2,
                    vw_mps2=st.vw_mps2,
                    v_cmd_mps=v_int,
                    omega_cmd_rad_s=w_int,
                    v_d_mps=p.v_max_mps,
                    omega_lb_rad_s=-w_max,
                    omega_ub_rad_s=w_max,
                    v_out_mps=v_out,
                    omega_out_rad_s=w_out,
                    v_none_mps=v_out,
                    omega_none_rad_s=w_out,
                    restricted=differs_from_none(v_out, w_out, v_out, w_out),
                    stopped=not held,
                    deadman=held,
                    true_roll_dtr_rad=ahead_roll,
                    true_pitch_dtr_rad=ahead_pitch,
                    incl_roll_rad=roll_i,
                    incl_pitch_rad=pitch_i,
                    joy_x=_dx(w_int, w_max),
                    joy_y=_dx(v_int, p.v_max_mps),
                    ff_x_center=0.0,  # f2: centre of [-omega_max, omega_max]
                    ff_x_deadband=DX_FULL,  # f3: the whole range is free
                    ff_y_center=DX_FULL,  # f1(v_d = v_max)
                    ff_y_deadband=DEADBAND_V,
                    margin_pitch_backward=_finite(w.pitch_backward),
                    margin_pitch_forward=_finite(w.pitch_forward),
                    margin_roll_right=_finite(w.roll_right),
                    margin_roll_left=_finite(w.roll_left),
                    fault_camera_stall="camera_stall" in faults,
                    fault_imu_unplug="imu_unplug" in faults,
                    fault_link_drop="link_drop" in faults,
                )
            )
            if world.ended:
                break
            v_prev = v_out
    except KeyboardInterrupt:
        interrupted = True
    outcome = world.finish("interrupted" if interrupted else "duration")
    record = builder.build()
    report = build_report(
        scenario.name, "none", scenario.duration_s, outcome, record, runner="ground-truth"
    )
    return DriveResult(report, record, outcome)


def _finite(x: float) -> float:
    return x if math.isfinite(x) else math.nan
