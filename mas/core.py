"""The MAS core: one cycle of frame -> line -> points -> terrain -> packet, and the gate from
received commands to the motors. Sans-IO: the daemon (real time) and the virtual-time runner
feed it the same values and move its datagrams; it never reads a clock or touches a device.

Per cycle the owner calls :meth:`MasCore.sense` with the newest sensor values, then
:meth:`MasCore.publish` when the packet can leave (T_a runs from the frame's capture to that
moment). Independently, at the motor rate, :meth:`MasCore.motor_output` gives the (v, omega) the
tracks may follow now: the newest accepted command under the a_c ramp, or a pitch-safe
controlled stop when the gate is latched (watchdog, e-stop, link loss, local fault).

Between the gate and the ramp the robot-side safety envelope (mas.safety, docs/envelope.md)
clamps every command to bounds computed from the MAS's own ``full`` prediction; its cut-off
latches a local fault. It is off only with ``MasCore(..., envelope=False)`` (``mas run
--unsafe``), and then ``unsafe`` is True.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from mas.command_gate import CommandGate, GateCommand, Latch
from mas.config import MasConfig
from mas.motors.kinematics import TwistLimiter
from mas.perception.geometry import SensorHead
from mas.perception.laser_line import LaserLine, LaserLineExtractor
from mas.safety import SafetyEnvelope
from mas.terrain import FullTerrainModel, PaperTerrainModel, SensorHealth
from protocol.config import LinkConfig
from protocol.events import Address, Connected, ConnectionLost, MessageReceived
from protocol.link import Link
from protocol.messages import (
    Command,
    CommandFlag,
    Envelope,
    EStop,
    FaultFlag,
    SupervisorMode,
    Telemetry,
)
from vehicle import G, pitch_bounds
from vehicle.prediction import TerrainPrediction

FloatArray = NDArray[np.float64]

_MIN_STOP_DECEL_MPS2 = 0.2  # even on a slope where no braking is "safe", still come to rest
_PUBLISHED_KEEP = 32  # packets awaiting their answer (a reply later than 32 cycles is not one)


@dataclass(frozen=True)
class SensorInputs:
    """What the drivers report at the start of a cycle."""

    image: NDArray[np.uint8] | None = None  # newest camera frame (grey), None if none/stalled
    frame_t_s: float | None = None  # its capture time, on the owner's clock
    camera: SensorHealth = SensorHealth.OK
    attitude: tuple[float, float] | None = None  # inclinometer (roll, pitch) in {B}
    inclinometer: SensorHealth = SensorHealth.OK
    v_mps: float = 0.0  # measured (motor readback / odometry)
    omega_rad_s: float = 0.0
    motor_ok: bool = True


@dataclass
class MasStats:
    cycles: int = 0
    ta_ms: list[float] = field(default_factory=list)
    watchdog_latency_ms: list[float] = field(default_factory=list)
    estops: int = 0
    envelope_interventions: int = 0  # commands the robot-side envelope changed (issue 9)
    envelope_active_s: float = 0.0
    # terrain packet sent -> the first command answering it (its terrain_cycle) received, ms
    response_ms: list[float] = field(default_factory=list)


class MasCore:
    def __init__(
        self,
        cfg: MasConfig,
        psk: bytes,
        *,
        random_bytes: Callable[[int], bytes] = os.urandom,
        envelope: bool = True,
    ) -> None:
        self.cfg = cfg
        self.params = cfg.vehicle
        self.link = Link.server(
            psk,
            LinkConfig.for_cycle(cfg.link.cycle_period_s, cfg.link.lost_after_cycles),
            random_bytes=random_bytes,
        )
        self.extractor = LaserLineExtractor(cfg.laser_line)
        self._heads: dict[tuple[int, int], SensorHead] = {}
        tau = cfg.inclinometer.filter_tau_s if cfg.inclinometer.compensate_acceleration else None
        # Both models run every cycle: full feeds the robot-side envelope whatever the operator
        # runs; the packet carries paper's single D_tr sample when the RCS supervisor is `paper`
        # (or when `[terrain] mode = "paper"` forces it, for experiments).
        self.full = FullTerrainModel(self.params, cfg.terrain, compensation_tau_s=tau)
        self.paper = PaperTerrainModel(self.params)
        self._force_paper = cfg.terrain.mode == "paper"
        self.gate = CommandGate(cfg.watchdog.command_timeout_s)
        self.limiter = TwistLimiter(self.params.a_c_mps2, self.params.a_c_mps2)
        self.cg_height_m = self.params.cg_height_m
        self.stats = MasStats()
        self.mode = SupervisorMode.FULL  # of the last accepted command: paper gets the paper packet
        self._cmd_v = 0.0  # last command in force, for the corridor's curvature
        self._cmd_w = 0.0
        self._cycle = 0
        self._frame_t: float | None = None
        self._sensors = SensorInputs()
        self._prediction = TerrainPrediction.unknown()
        self.full_prediction = self._prediction
        self._faults = FaultFlag.NONE
        self._attitude = (0.0, 0.0)
        self._trip_pending: float | None = (
            None  # watchdog trip awaiting its first decreasing output
        )
        self._last_out = (0.0, 0.0)
        # The robot-side envelope (issue 9, mas.safety): off only with `mas run --unsafe`.
        self.envelope_enabled = envelope
        self.safety = SafetyEnvelope(
            self.params, cfg.envelope, age_step_s=cfg.link.cycle_period_s / 2
        )
        # Hooks for the owner (the real-time daemon): flags only it can know (TIMING_BUDGET,
        # LOOP_STALL, MOTOR_STALE), OR'ed into every packet; and what it records per cycle.
        self.extra_faults = FaultFlag.NONE
        self.last_line: LaserLine | None = None  # this cycle's laser line, None without a frame
        self.last_telemetry: Telemetry | None = None  # the packet publish() sent last
        self.last_command: tuple[float, float, int] | None = None  # accepted (v, omega, seq)
        self._published: dict[int, float] = {}  # packet cycle -> when it left (response time)

    # --- link ---------------------------------------------------------------------------------

    def receive_datagram(self, data: bytes, addr: Address, now: float) -> None:
        self.link.receive_datagram(data, addr, now)
        self._drain(now)

    def handle_timer(self, now: float) -> None:
        self.link.handle_timer(now)
        self._drain(now)

    def _drain(self, now: float) -> None:
        while (ev := self.link.next_event()) is not None:
            if isinstance(ev, Connected):
                self.gate.new_session()
            elif isinstance(ev, ConnectionLost):
                self.gate.link_lost(now)
            elif isinstance(ev, MessageReceived) and ev.newest:
                msg = ev.message
                if isinstance(msg, Command):
                    self._on_command(msg, ev.seq, now)
                elif isinstance(msg, EStop):
                    self.stats.estops += 1
                    self.gate.offer(GateCommand(0.0, 0.0, estop=True), ev.seq, now)

    def _on_command(self, cmd: Command, seq: int, now: float) -> None:
        sent = self._published.pop(cmd.terrain_cycle, None)  # only the first answer counts
        if sent is not None:
            self.stats.response_ms.append(max(0.0, now - sent) * 1e3)
        flags = cmd.flags
        accepted = self.gate.offer(
            GateCommand(
                cmd.v_mps,
                cmd.omega_rad_s,
                deadman=bool(flags & CommandFlag.DEADMAN),
                estop=bool(flags & CommandFlag.ESTOP),
                reenable=bool(flags & CommandFlag.REENABLE),
            ),
            seq,
            now,
        )
        self.mode = cmd.supervisor
        if accepted:
            self._cmd_v, self._cmd_w = cmd.v_mps, cmd.omega_rad_s
            self.last_command = (cmd.v_mps, cmd.omega_rad_s, seq)
            self._faults &= ~FaultFlag.COMMAND_REJECTED
        else:
            self._faults |= FaultFlag.COMMAND_REJECTED

    # --- the sensing cycle --------------------------------------------------------------------

    def head_for(self, width_px: int, height_px: int) -> SensorHead:
        key = (width_px, height_px)
        if key not in self._heads:
            self._heads[key] = self.cfg.sensor_head.head_for(width_px, height_px)
        return self._heads[key]

    def points_from_image(self, image: NDArray[np.uint8]) -> FloatArray:
        """Laser points in {B}, one row per image column (NaN where the column has no line)."""
        line = self.extractor(image)
        self.last_line = line
        h, w = image.shape
        cols = np.arange(w, dtype=np.float64)
        rows = np.asarray(line.rows, dtype=np.float64)
        pts: FloatArray = self.head_for(w, h).triangulate(cols, rows)
        return pts

    def sense(self, now: float, s: SensorInputs) -> TerrainPrediction:
        """Update the terrain model from this cycle's sensors; returns the prediction to send."""
        self._sensors = s
        self.last_line = None
        camera = s.camera
        if s.image is not None and camera is SensorHealth.OK:
            try:
                points = self.points_from_image(s.image)
            except ValueError:  # a frame of the wrong shape or type: the camera is not usable
                points, camera = np.empty((0, 3)), SensorHealth.FAULT
        else:
            points = np.empty((0, 3))
            if camera is SensorHealth.OK:
                camera = SensorHealth.STALE
        att = s.attitude
        imu = s.inclinometer if att is not None else SensorHealth.FAULT
        roll, pitch = att if att is not None else self._attitude
        if att is not None and not (math.isfinite(roll) and math.isfinite(pitch)):
            roll, pitch, imu = self._attitude[0], self._attitude[1], SensorHealth.FAULT
        self._attitude = (roll, pitch)
        v, w = s.v_mps, s.omega_rad_s
        if not (math.isfinite(v) and math.isfinite(w)):
            v, w = 0.0, 0.0
        curvature = self._cmd_w / self._cmd_v if abs(self._cmd_v) > 0.05 else None
        full_pred = self.full.update(
            now,
            points,
            v,
            w,
            roll,
            pitch,
            path_curvature_per_m=curvature,
            reverse=self._cmd_v < 0,
            cg_height_m=self.cg_height_m,
            camera=camera,
            inclinometer=imu,
        )
        paper_pred = self.paper.update(
            now, points, v, w, roll, pitch, camera=camera, inclinometer=imu
        )
        self.full_prediction = full_pred
        if self.envelope_enabled:
            trip = self.safety.sense(now, full_pred, v, att, self.cg_height_m)
            if trip is not None:
                self.local_fault(trip.text, now)
        paper = self._force_paper or self.mode is SupervisorMode.PAPER
        self._prediction = paper_pred if paper else full_pred
        self._frame_t = s.frame_t_s if s.frame_t_s is not None else now
        self._faults = self._fault_flags(camera, imu, s.motor_ok)
        return self._prediction

    def _fault_flags(self, camera: SensorHealth, imu: SensorHealth, motor_ok: bool) -> FaultFlag:
        f = self._faults & FaultFlag.COMMAND_REJECTED
        if camera is SensorHealth.STALE:
            f |= FaultFlag.CAMERA_STALE
        elif camera is SensorHealth.FAULT:
            f |= FaultFlag.CAMERA_FAULT
        if imu is SensorHealth.STALE:
            f |= FaultFlag.IMU_STALE
        elif imu is SensorHealth.FAULT:
            f |= FaultFlag.IMU_FAULT
        if not motor_ok:
            f |= FaultFlag.MOTOR_FAULT
        latch = self.gate.latch
        if latch is Latch.WATCHDOG or latch is Latch.LINK or latch is Latch.FAULT:
            # a local fault is a stop the robot made by itself too: the RCS must re-arm
            f |= FaultFlag.WATCHDOG_STOP_LATCHED
        elif latch is Latch.ESTOP:
            f |= FaultFlag.ESTOP_LATCHED
        elif latch is Latch.NOT_ENABLED:
            f |= FaultFlag.NOT_ENABLED
        return f

    def publish(self, now: float) -> int | None:
        """Send this cycle's terrain packet; ``now`` is when it leaves (the end of T_a)."""
        frame_t = self._frame_t if self._frame_t is not None else now
        ta_ms = max(0.0, (now - frame_t) * 1e3)
        self.stats.cycles += 1
        self.stats.ta_ms.append(ta_ms)
        self._cycle += 1
        s = self._sensors
        roll, pitch = self._attitude
        envelope = self._envelope_report()  # sets FaultFlag.ENVELOPE_ACTIVE for this packet
        msg = Telemetry(
            cycle=self._cycle,
            mas_time_s=max(0.0, now),
            v_mps=s.v_mps if math.isfinite(s.v_mps) else 0.0,
            omega_rad_s=s.omega_rad_s if math.isfinite(s.omega_rad_s) else 0.0,
            roll_rad=roll,
            pitch_rad=pitch,
            faults=self._faults | self.extra_faults,
            ta_ms=min(ta_ms, 60_000.0),
            cg_height_m=self.cg_height_m,
            terrain=self._prediction,
            envelope=envelope,
        )
        self.last_telemetry = msg
        seq = self.link.send(msg, now)
        if seq is not None:
            self._published[self._cycle] = now
            if len(self._published) > _PUBLISHED_KEEP:
                del self._published[next(iter(self._published))]
        return seq

    def packet_left(self, now: float) -> None:
        """The last published packet left at ``now`` (its ``sendto`` returned): the response
        time of its answer counts from there, not from before it was encoded."""
        if self._cycle in self._published:
            self._published[self._cycle] = now

    @property
    def unsafe(self) -> bool:
        """The envelope is off (`mas run --unsafe`): the daemon warns every cycle."""
        return not self.envelope_enabled

    def _envelope_report(self) -> Envelope:
        """This packet's Telemetry.envelope (and FaultFlag.ENVELOPE_ACTIVE) since the last one."""
        if not self.envelope_enabled:
            return Envelope()
        rep = self.safety.take_cycle_report()
        st = self.safety.stats
        self.stats.envelope_interventions = st.interventions
        self.stats.envelope_active_s = st.active_s
        if not rep.active:
            self._faults &= ~FaultFlag.ENVELOPE_ACTIVE
            return Envelope()
        self._faults |= FaultFlag.ENVELOPE_ACTIVE
        return Envelope(int(rep.reason), rep.v_mps, rep.omega_rad_s)

    # --- motors -------------------------------------------------------------------------------

    def stop_decel_mps2(self) -> float:
        """A braking rate that keeps the current terrain's pitch bound (DESIGN.md §5): a hard stop
        downhill can pitch the robot over, so brake no harder than a_lb allows (minus the margin)."""
        p = self.params.with_cg_height(self.cg_height_m)
        a_lb, a_ub = pitch_bounds(p, *self._attitude)
        margin = self.cfg.watchdog.stop_margin_g * G
        allowed = -a_lb - margin if self.limiter.v_mps >= 0 else a_ub - margin
        return min(p.a_c_mps2, max(_MIN_STOP_DECEL_MPS2, allowed))

    def motor_output(self, now: float, dt_s: float) -> tuple[float, float]:
        """The (v, omega) for the motor interface now, after the gate and the a_c ramp."""
        trips = self.gate.watchdog_trips
        out = self.gate.output(now)
        if self.gate.watchdog_trips != trips and self.gate.last_accepted_t is not None:
            self._trip_pending = self.gate.last_accepted_t
        v_t, w_t = out.v_mps, out.omega_rad_s
        decel = self.stop_decel_mps2() if out.stopping else None
        if self.envelope_enabled:
            # the envelope bounds the target the ramp drives to, and the ramp's rates
            if out.stopping:
                self.safety.idle()
            else:
                c = self.safety.motor(now, dt_s, v_t, w_t, self.limiter.v_mps)
                v_t, w_t, decel = c.v_mps, c.omega_rad_s, c.decel_mps2
        v, w = self.limiter.step(v_t, w_t, dt_s, decel)
        if self._trip_pending is not None and (abs(v) < abs(self._last_out[0]) or v == 0.0):
            self.stats.watchdog_latency_ms.append((now - self._trip_pending) * 1e3)
            self._trip_pending = None
        self._last_out = (v, w)
        return v, w

    def local_fault(self, reason: str, now: float) -> None:
        """A local fault (sensor loss, loop stall, envelope cut-off): stop and latch."""
        self.gate.fault(reason, now)

    def set_cg_height(self, cg_height_m: float) -> None:
        if math.isfinite(cg_height_m) and 0.0 < cg_height_m <= 5.0:
            self.cg_height_m = cg_height_m
