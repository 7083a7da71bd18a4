"""The simulated world of one scenario, in virtual time: what every runner drives.

``SimWorld`` bundles the vehicle on its terrain, the referee, the inclinometer, the laser camera
and the scenario's operator script and faults behind the calls a runner makes each cycle:

    frame = world.camera_frame()      # None while a camera_stall fault is active
    tilt = world.inclinometer()       # None while imu_unplug is active
    world.link_up                     # False while link_drop is active
    step = world.operator()           # the scripted operator input now
    world.drive(v_cmd, omega_cmd, T)  # the motors follow the command for T seconds

It is sans-IO and keeps its own clock (``now``); the ground-truth driver (sim.drive) and the
virtual-time runner with the real MAS and RCS cores use it alike. Once the vehicle has turned
over or left the map, ``ended`` is set and ``drive`` refuses to go on.
"""

from __future__ import annotations

import math

import numpy as np

from rcs.input.script import OperatorStep
from sim.referee import Judgement, Referee
from sim.render import LaserRenderer, RenderedFrame
from sim.report import EndReason, RunOutcome
from sim.scenario import Scenario
from sim.tilt_sensor import SimInclinometer
from sim.vehicle import VehicleSim, VehicleState


class SimWorld:
    """One scenario's world. ``render=False`` skips building the camera (ground truth only)."""

    def __init__(self, scenario: Scenario, *, render: bool = True) -> None:
        self.scenario = scenario
        p = scenario.vehicle
        self.vehicle = VehicleSim(
            p,
            scenario.terrain,
            scenario.motor,
            x_m=scenario.start.x_m,
            y_m=scenario.start.y_m,
            yaw_rad=math.radians(scenario.start.yaw_deg),
            ahead_m=(p.d_tr_m,),
        )
        self.referee = Referee(p)
        self.tilt = SimInclinometer(
            scenario.inclinometer, self.vehicle.state, np.random.default_rng([scenario.seed, 0x1C1])
        )
        self.camera = (
            LaserRenderer(scenario.terrain, scenario.render, seed=scenario.seed) if render else None
        )
        self.distance_m = 0.0
        self.end_reason: EndReason | None = None
        self._final = self.vehicle.state
        self._faults_t = math.nan
        self._faults_now: frozenset[str] = frozenset()

    # --- what the sensors and the operator give now ---

    @property
    def now(self) -> float:
        return self._final.t_s

    @property
    def state(self) -> VehicleState:
        """The true state now (at the tip step after a turnover)."""
        return self._final

    @property
    def ended(self) -> bool:
        return self.end_reason is not None

    def faults(self) -> frozenset[str]:
        now = self.now
        if now != self._faults_t:  # asked many times per step by a runner: once per instant
            self._faults_t, self._faults_now = now, self.scenario.faults_at(now)
        return self._faults_now

    @property
    def link_up(self) -> bool:
        return "link_drop" not in self.faults()

    def operator(self) -> OperatorStep | None:
        return self.scenario.operator_at(self.now)

    def camera_frame(self) -> RenderedFrame | None:
        """The laser camera's frame now, or None during a camera stall."""
        if self.camera is None:
            raise RuntimeError("this world was built with render=False")
        if "camera_stall" in self.faults():
            return None
        return self.camera.render(self._final)

    def inclinometer(self) -> tuple[float, float] | None:
        """(roll_rad, pitch_rad) as the sensor reads now, or None while it is unplugged."""
        reading = self.tilt.read()  # drawn even when unplugged: noise stays seeded per read
        return None if "imu_unplug" in self.faults() else reading

    def truth_ahead(self) -> tuple[float, float]:
        """True (roll, pitch) the vehicle would rest at D_tr straight ahead (NaN off the map)."""
        return self.vehicle.ahead[0] if self.vehicle.ahead else (math.nan, math.nan)

    # --- moving ---

    def drive(self, v_cmd_mps: float, omega_cmd_rad_s: float, duration_s: float) -> Judgement:
        """The motors follow (v, omega) for ``duration_s`` (whole steps, at least one)."""
        if self.ended:
            raise RuntimeError(f"the run has ended ({self.end_reason})")
        dt = self.scenario.motor.step_s
        steps = max(1, round(duration_s / dt))
        traj = self.vehicle.advance(v_cmd_mps, omega_cmd_rad_s, steps)
        self.tilt.update(traj)
        judged = self.referee.judge(traj)
        tip = judged.tip_index
        self.distance_m += traj.distance_m(None if tip is None else tip + 1)
        if tip is not None:
            self._final = traj.state(tip)
            self.end_reason = "turnover"
        else:
            self._final = self.vehicle.state
            if traj.off_map:
                self.end_reason = "off_map"
        return judged

    def finish(self, reason: EndReason | None = None) -> RunOutcome:
        """The run's outcome; ``reason`` (duration, interrupted) applies if it had not ended."""
        end: EndReason = self.end_reason or reason or "duration"
        s = self._final
        return RunOutcome(
            end_reason=end,
            duration_s=s.t_s,
            distance_m=self.distance_m,
            final_pose=(s.x_m, s.y_m, s.yaw_rad),
            min_margin=self.referee.min_margin,
            min_margin_t_s=self.referee.min_margin_t_s,
            turnover_t_s=self.referee.turnover_t_s,
            turnover_kind=self.referee.turnover_kind,
        )
