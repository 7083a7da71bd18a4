"""The virtual-time runner: the real MAS and RCS cores, the real link (encoded, authenticated,
decoded, optionally through a seeded lossy link), the simulated world, all stepped on one
simulated clock with no sockets and no sleeps.

Events run in time order from one heap: MAS cycles every T_s (frame -> line -> points -> terrain
-> packet), motor ticks (the MAS's motor output drives the simulated vehicle), datagram
deliveries, and both cores' timers (the RCS command stream every T_s/2, link heartbeats and
handshakes). One ``CycleRow`` is recorded per MAS cycle.
"""

from __future__ import annotations

import heapq
import math
import random
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from mas.config import MasConfig, MasLinkConfig
from mas.core import MasCore, SensorInputs
from mas.terrain import SensorHealth
from protocol.events import Address
from protocol.faults import FaultConfig, FaultModel
from rcs.config import RcsConfig, RcsLinkConfig
from rcs.core import RcsCore
from rcs.supervisor import Decision, Intent
from sim.record import CycleRow, RecordBuilder, RunRecord
from sim.report import RunOutcome, build_report
from sim.scenario import Scenario
from sim.world import SimWorld
from vehicle.prediction import TerrainPrediction

MAS_ADDR: Address = ("10.0.0.1", 47800)
RCS_ADDR: Address = ("10.0.0.2", 40000)
_PSK = bytes(range(32))  # virtual time only: no secret crosses a real wire

# event kinds, in the order they run at one instant: sensors before motors, deliveries last
_CYCLE, _MOTOR, _TO_MAS, _TO_RCS = 0, 1, 2, 3


@dataclass(frozen=True)
class RunOptions:
    supervisor: str = "full"
    envelope: bool = False  # the robot-side safety envelope (off: measure the RCS modes alone)
    render: bool = True  # camera rendering and laser-line vision (off: ideal laser points)
    link: FaultConfig | None = None  # lossy link model, both directions
    cycle_period_s: float = 0.1
    motor_period_s: float = 0.02
    camera_stall_timeout_s: float = 0.3
    imu_stale_timeout_s: float = 0.3


@dataclass
class RunResult:
    report: dict[str, Any]
    record: RunRecord
    outcome: RunOutcome
    mas: MasCore
    rcs: RcsCore
    extra: dict[str, Any] = field(default_factory=dict)


def configs(scenario: Scenario, opts: RunOptions) -> tuple[MasConfig, RcsConfig]:
    """The daemons' default configs with the scenario's vehicle and the run's cycle period."""
    # Both compensators model the scenario's sensor: its gyro-stabilisation tau, and none at
    # all for an ideal sensor (compensating an error that is not there would add one).
    incl = scenario.inclinometer
    mas = MasConfig()
    mas = replace(
        mas,
        vehicle=scenario.vehicle,
        link=MasLinkConfig(cycle_period_s=opts.cycle_period_s),
        watchdog=replace(mas.watchdog, motor_period_s=opts.motor_period_s),
        inclinometer=replace(
            mas.inclinometer, compensate_acceleration=incl.accel_error, filter_tau_s=incl.tau_s
        ),
    )
    rcs = RcsConfig()
    rcs = replace(
        rcs,
        vehicle=scenario.vehicle,
        link=RcsLinkConfig(cycle_period_s=opts.cycle_period_s),
        supervisor=replace(
            rcs.supervisor, compensate_inclinometer=incl.accel_error, inclinometer_tau_s=incl.tau_s
        ),
    )
    return mas, rcs


class _Clocked:
    """The heap of timed events and the two cores' datagram plumbing."""

    def __init__(
        self, mas: MasCore, rcs: RcsCore, world: SimWorld, opts: RunOptions, seed: int
    ) -> None:
        self.mas, self.rcs, self.world = mas, rcs, world
        self.heap: list[tuple[float, int, int, bytes]] = []
        self.order = 0
        cfg = opts.link
        self.c2s = FaultModel(cfg, seed=seed * 2 + 1) if cfg is not None else None
        self.s2c = FaultModel(cfg, seed=seed * 2 + 2) if cfg is not None else None
        self.dropped_by_fault = 0

    def push(self, t: float, kind: int, data: bytes = b"") -> None:
        self.order += 1
        heapq.heappush(self.heap, (t, kind, self.order, data))

    def flush(self, now: float) -> None:
        up = self.world.link_up
        for link, model, kind in (
            (self.rcs.link, self.c2s, _TO_MAS),
            (self.mas.link, self.s2c, _TO_RCS),
        ):
            for data, _addr in link.datagrams_to_send(now):
                if not up:
                    self.dropped_by_fault += 1
                    continue
                for at, d in model.process(data, now) if model is not None else [(now, data)]:
                    self.push(at, kind, d)

    def next_time(self) -> float:
        t = self.heap[0][0] if self.heap else math.inf
        t_mas, t_rcs = self.mas.link.get_timer(), self.rcs.get_timer()
        if t_mas is not None and t_mas < t:
            t = t_mas
        if t_rcs is not None and t_rcs < t:
            t = t_rcs
        return t


def run_scenario(scenario: Scenario, opts: RunOptions | None = None) -> RunResult:
    """Run one scenario to its end (duration, turnover or off-map). Deterministic per seed."""
    opts = opts or RunOptions()
    mas_cfg, rcs_cfg = configs(scenario, opts)
    rng = random.Random(scenario.seed)
    mas = MasCore(mas_cfg, _PSK, random_bytes=rng.randbytes, envelope=opts.envelope)
    rcs = RcsCore(
        rcs_cfg, _PSK, MAS_ADDR, mode=opts.supervisor, random_bytes=rng.randbytes, start_armed=True
    )
    world = SimWorld(scenario, render=opts.render)
    if opts.render:
        head = mas.head_for(scenario.render.width_px, scenario.render.height_px)
        assert world.camera is not None
        world.camera.head = head  # one camera model on both sides of the simulated lens
    clk = _Clocked(mas, rcs, world, opts, scenario.seed)
    period = opts.cycle_period_s
    n_cycles = max(1, math.ceil(scenario.duration_s / period - 1e-9))
    t_end = n_cycles * period
    for k in range(n_cycles):
        clk.push(k * period, _CYCLE)
    dt_m = opts.motor_period_s
    for i in range(math.ceil(t_end / dt_m - 1e-9)):
        clk.push(i * dt_m, _MOTOR)
    rec = _Recorder(scenario, opts, rcs)
    rcs.connect(0.0)
    interrupted = False
    intent_t, intent = math.nan, Intent(0.0, 0.0, deadman=False)
    last_frame_t = 0.0
    last_imu_t = 0.0
    try:
        while not world.ended:
            now = clk.next_time()
            if now >= t_end:
                break
            if world.now != intent_t:  # the script is a function of the world's clock
                intent_t, intent = world.now, _intent(world)
            rcs.set_intent(intent)
            if clk.heap and clk.heap[0][0] <= now:
                _, kind, _, data = heapq.heappop(clk.heap)
                if kind == _CYCLE:
                    frame, last_frame_t, imu, last_imu_t = _sensors(
                        world, opts, now, last_frame_t, last_imu_t
                    )
                    st = world.state
                    mas.sense(
                        now,
                        SensorInputs(
                            image=frame,
                            frame_t_s=now,
                            camera=_health(now - last_frame_t, opts.camera_stall_timeout_s),
                            attitude=imu,
                            inclinometer=_health(now - last_imu_t, opts.imu_stale_timeout_s),
                            v_mps=st.v_mps,
                            omega_rad_s=st.omega_rad_s,
                        ),
                    )
                    mas.publish(now)
                    rec.cycle_start(world, mas, imu)
                elif kind == _MOTOR:
                    v, w = mas.motor_output(now, dt_m)
                    rec.motor(world.drive(v, w, dt_m))
                elif kind == _TO_MAS:
                    mas.receive_datagram(data, RCS_ADDR, now)
                else:
                    rcs.receive_datagram(data, MAS_ADDR, now)
            else:
                t_mas = mas.link.get_timer()
                if t_mas is not None and t_mas <= now:
                    mas.handle_timer(now)
                t_rcs = rcs.get_timer()
                if t_rcs is not None and t_rcs <= now:
                    rcs.handle_timer(now)
            clk.flush(now)
    except KeyboardInterrupt:
        interrupted = True
    rec.close_cycle()
    outcome = world.finish("interrupted" if interrupted else "duration")
    record = rec.builder.build()
    link = rcs.link.stats().report()
    report = build_report(
        scenario.name,
        opts.supervisor,
        scenario.duration_s,
        outcome,
        record,
        envelope="on" if opts.envelope else "off",
        runner="virtual-time",
        commands_accepted=mas.gate.accepted,
        watchdog_trips=mas.gate.watchdog_trips,
        link=link,
        **envelope_report(mas),
    )
    return RunResult(report, record, outcome, mas, rcs)


def envelope_report(mas: MasCore) -> dict[str, Any]:
    """The robot-side envelope's report fields (zero / null while it is off)."""
    st = mas.safety.stats
    trip = mas.safety.tripped if mas.envelope_enabled else None
    return {
        "envelope_interventions": mas.stats.envelope_interventions,
        "envelope_active_s": round(mas.stats.envelope_active_s, 6),
        "envelope_episodes": st.episodes,
        "envelope_reasons": dict(sorted(st.by_reason.items())),
        "envelope_cutoff": trip.reason.label if trip is not None else None,
    }


def _intent(world: SimWorld) -> Intent:
    op = world.operator()
    if op is None:
        return Intent(0.0, 0.0, deadman=False)
    return Intent(op.v_mps, math.radians(op.omega_dps), deadman=op.deadman)


def _health(age_s: float, timeout_s: float) -> SensorHealth:
    return SensorHealth.OK if age_s <= timeout_s else SensorHealth.STALE


def _sensors(
    world: SimWorld, opts: RunOptions, now: float, last_frame_t: float, last_imu_t: float
) -> tuple[np.ndarray[Any, np.dtype[np.uint8]] | None, float, tuple[float, float] | None, float]:
    frame = None
    if opts.render:
        rendered = world.camera_frame()
        if rendered is not None:
            frame, last_frame_t = rendered.image, now
    imu = world.inclinometer()
    if imu is not None:
        last_imu_t = now
    return frame, last_frame_t, imu, last_imu_t


def _pred_at(pred: TerrainPrediction, d_m: float) -> tuple[float, float]:
    """The prediction's attitude at D_tr: the sample nearest to it ahead (NaN if none)."""
    ahead = [s for s in pred.samples if s.distance_m > 0]
    if not pred.usable or not ahead:
        return math.nan, math.nan
    s = min(ahead, key=lambda s: abs(s.distance_m - d_m))
    return s.roll_rad, s.pitch_rad


class _Recorder:
    """Builds one CycleRow per MAS cycle from the truth, the RCS's decision and the margins."""

    def __init__(self, scenario: Scenario, opts: RunOptions, rcs: RcsCore) -> None:
        p = scenario.vehicle
        self.p = p
        self.rcs = rcs
        self.builder = RecordBuilder(
            scenario=scenario.name,
            supervisor=opts.supervisor,
            runner="virtual-time",
            cycle_period_s=opts.cycle_period_s,
            seed=scenario.seed,
            cg_height_m=p.cg_height_m,
            d_tr_m=p.d_tr_m,
        )
        self._row: dict[str, Any] | None = None
        self._margins = [math.inf] * 4

    def cycle_start(self, world: SimWorld, mas: MasCore, imu: tuple[float, float] | None) -> None:
        self.close_cycle()
        st = world.state
        it = self.rcs.operator_intent
        d: Decision | None = self.rcs.decision
        sp = self.rcs.springs
        faults = world.faults()
        pr, pp = _pred_at(mas.full_prediction, self.p.d_tr_m)
        ar, ap = world.truth_ahead()
        m = self.rcs.matcher
        w_max = self.p.omega_max_rad_s
        v_out = d.v_mps if d is not None else 0.0
        w_out = d.omega_rad_s if d is not None else 0.0
        self._row = dict(
            t_s=st.t_s,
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
            v_cmd_mps=it.v_mps if it.deadman else 0.0,
            omega_cmd_rad_s=it.omega_rad_s if it.deadman else 0.0,
            v_d_mps=d.v_d_mps if d is not None else 0.0,
            omega_lb_rad_s=d.omega_lb_rad_s if d is not None else -w_max,
            omega_ub_rad_s=d.omega_ub_rad_s if d is not None else w_max,
            v_out_mps=v_out,
            omega_out_rad_s=w_out,
            v_none_mps=d.none_v_mps if d is not None else 0.0,
            omega_none_rad_s=d.none_omega_rad_s if d is not None else 0.0,
            restricted=bool(d is not None and d.restricted),
            stopped=bool(d is None or d.stop is not None),
            deadman=it.deadman,
            pred_roll_rad=pr,
            pred_pitch_rad=pp,
            true_roll_dtr_rad=ar,
            true_pitch_dtr_rad=ap,
            incl_roll_rad=imu[0] if imu is not None else math.nan,
            incl_pitch_rad=imu[1] if imu is not None else math.nan,
            joy_x=1e4 * m.omega.position(it.omega_rad_s),
            joy_y=1e4 * m.v.position(it.v_mps),
            ff_x_center=sp.x.center if sp is not None else math.nan,
            ff_x_deadband=sp.x.deadband if sp is not None else math.nan,
            ff_y_center=sp.y.center if sp is not None else math.nan,
            ff_y_deadband=sp.y.deadband if sp is not None else math.nan,
            fault_camera_stall="camera_stall" in faults,
            fault_imu_unplug="imu_unplug" in faults,
            fault_link_drop="link_drop" in faults,
        )
        self._margins = [math.inf] * 4

    def motor(self, judged: Any) -> None:
        w = judged.worst
        vals = (w.pitch_backward, w.pitch_forward, w.roll_right, w.roll_left)
        self._margins = [
            min(a, b) if math.isfinite(b) else a for a, b in zip(self._margins, vals, strict=True)
        ]

    def close_cycle(self) -> None:
        if self._row is None:
            return
        names = (
            "margin_pitch_backward",
            "margin_pitch_forward",
            "margin_roll_right",
            "margin_roll_left",
        )
        for n, v in zip(names, self._margins, strict=True):
            self._row[n] = v if math.isfinite(v) else math.nan
        self.builder.append(CycleRow(**self._row))
        self._row = None
