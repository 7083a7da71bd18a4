"""Tracked-vehicle simulation on a heightmap, sans-IO (DESIGN.md §1 virtual-time mode).

The vehicle follows a commanded (v, omega) through its motor model: a first-order lag with time
constant ``tau_s`` whose rate is limited to the acceleration limit (a_c by default) and the angular
acceleration limit. It integrates at a fixed step (100 Hz by default). Its attitude is the
rigid-body resting pose of two rigid tracks on the terrain (the programme of
``vehicle.pose``, solved exactly by its ``RestingSolver``), never a plane fit.

Speed is along the ground: the horizontal motion is v*cos(pitch) along the heading, and the yaw
rate is omega*cos(roll)/cos(pitch) (the body rate about a tilted Z_b). Within one ``advance`` call
the attitude in those factors is the one at the start of the call; the resting poses of all its
steps are then solved in one vectorised call, which is what makes a step cheap. Over a 0.1 s call
the factors change by well under 1 % except on a step edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from common import jit
from sim import kernels
from sim.heightmap import Heightmap
from vehicle import VehicleParams
from vehicle.pose import RestingSolver, track_sample_offsets

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class MotorModel:
    """How the drive train follows a command (scenario table ``[motor]``)."""

    tau_s: float = field(
        default=0.05, metadata={"ge": 0, "le": 2, "help": "first-order lag of the speed loops"}
    )
    accel_limit_mps2: float | None = field(
        default=None,
        metadata={"gt": 0, "le": 50, "help": "longitudinal acceleration limit (default: a_c)"},
    )
    alpha_limit_dps2: float = field(
        default=720.0, metadata={"gt": 0, "le": 1e5, "help": "angular acceleration limit"}
    )
    step_s: float = field(
        default=0.01,
        metadata={"gt": 0, "le": 0.01, "help": "fixed integration step (100 Hz or faster)"},
    )
    sample_spacing_m: float = field(
        default=0.02, metadata={"gt": 0, "le": 0.2, "help": "terrain sample spacing under a track"}
    )


@dataclass(frozen=True)
class VehicleState:
    """The truth at one instant. Angles in radians, shared sign conventions (vehicle/__init__)."""

    t_s: float
    x_m: float
    y_m: float
    yaw_rad: float
    z_m: float  # height of the contact plane under the vehicle centre
    roll_rad: float  # positive = left side up
    pitch_rad: float  # positive = nose down
    v_mps: float
    omega_rad_s: float  # positive = left turn
    a_mps2: float  # longitudinal acceleration during the last step
    vw_mps2: float  # lateral load v*omega

    @property
    def position_w(self) -> FloatArray:
        return np.array([self.x_m, self.y_m, self.z_m])


@dataclass(frozen=True)
class Trajectory:
    """The states at the end of each step of one ``advance`` call, as arrays of one length."""

    t_s: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray
    z_m: FloatArray
    roll_rad: FloatArray
    pitch_rad: FloatArray
    v_mps: FloatArray
    omega_rad_s: FloatArray
    a_mps2: FloatArray
    vw_mps2: FloatArray
    step_s: float
    off_map: bool  # the vehicle left the map after the last state listed here

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    def state(self, i: int) -> VehicleState:
        return VehicleState(
            float(self.t_s[i]),
            float(self.x_m[i]),
            float(self.y_m[i]),
            float(self.yaw_rad[i]),
            float(self.z_m[i]),
            float(self.roll_rad[i]),
            float(self.pitch_rad[i]),
            float(self.v_mps[i]),
            float(self.omega_rad_s[i]),
            float(self.a_mps2[i]),
            float(self.vw_mps2[i]),
        )

    def distance_m(self, upto: int | None = None) -> float:
        """Integral of |v| dt over the first ``upto`` steps (all by default), each step counted at
        its end speed."""
        v = self.v_mps if upto is None else self.v_mps[:upto]
        return float(np.abs(v).sum() * self.step_s)


class OffMapError(ValueError):
    """The vehicle's footprint is not fully on the map."""


class VehicleSim:
    """A differential-drive tracked vehicle on a terrain. Call ``advance`` with the motor command."""

    def __init__(
        self,
        params: VehicleParams,
        terrain: Heightmap,
        motor: MotorModel | None = None,
        *,
        x_m: float = 0.0,
        y_m: float = 0.0,
        yaw_rad: float = 0.0,
        t_s: float = 0.0,
        ahead_m: tuple[float, ...] = (),
    ) -> None:
        self.params = params
        self.terrain = terrain
        self.motor = motor or MotorModel()
        self.ahead_m = tuple(float(d) for d in ahead_m)
        self._offsets = track_sample_offsets(params.track_length_m, self.motor.sample_spacing_m)
        hw = params.track_width_m / 2.0
        self._lat = np.array([hw, -hw])  # left, right
        self._solver = RestingSolver(self._offsets, hw)
        self._a_lim = self.motor.accel_limit_mps2 or params.a_c_mps2
        self._alpha_lim = math.radians(self.motor.alpha_limit_dps2)
        self._ahead_d = np.asarray(self.ahead_m, dtype=np.float64)
        jit.warm_up("sim.kernels")
        d = self._ahead_d
        roll, pitch, z = self._rest(
            np.array(
                [
                    np.concatenate([[x_m], x_m + d * math.cos(yaw_rad)]),
                    np.concatenate([[y_m], y_m + d * math.sin(yaw_rad)]),
                    np.full(1 + d.size, yaw_rad),
                ]
            )
        )
        ahead = tuple(zip(roll[1:].tolist(), pitch[1:].tolist(), strict=True))
        if not np.isfinite(z[0]):
            raise OffMapError(
                f"start: the vehicle at ({x_m:.2f}, {y_m:.2f}) is not fully on the map; "
                "move it inside the terrain extent"
            )
        self._state = VehicleState(
            t_s, x_m, y_m, yaw_rad, float(z[0]), float(roll[0]), float(pitch[0]), 0, 0, 0, 0
        )
        self._ahead = ahead
        self._off_map = False

    @property
    def state(self) -> VehicleState:
        return self._state

    @property
    def off_map(self) -> bool:
        return self._off_map

    @property
    def ahead(self) -> tuple[tuple[float, float], ...]:
        """(roll, pitch) the vehicle would rest at ``ahead_m`` straight ahead of its current pose
        (NaN off the map): the ground truth a terrain predictor aims at."""
        return self._ahead

    def advance(self, v_cmd_mps: float, omega_cmd_rad_s: float, steps: int) -> Trajectory:
        """Drive ``steps`` fixed steps under a constant command; returns the state after each.

        The command is clipped to the vehicle's limits (the motors cannot do more). When the
        footprint leaves the map the trajectory stops at the last state on it (``off_map``).
        """
        if self._off_map:
            raise OffMapError("the vehicle has left the map; the run is over")
        if steps < 1:
            raise ValueError("steps must be at least 1")
        if not (math.isfinite(v_cmd_mps) and math.isfinite(omega_cmd_rad_s)):
            raise ValueError("the motor command must be finite")
        p, s0 = self.params, self._state
        u_v = min(max(v_cmd_mps, -p.v_rev_max_mps), p.v_max_mps)
        u_w = min(max(omega_cmd_rad_s, -p.omega_max_rad_s), p.omega_max_rad_s)
        dt = self.motor.step_s
        lag = max(self.motor.tau_s, dt)  # never overshoot in one step
        a_lim, al_lim = self._a_lim, self._alpha_lim
        slope = math.cos(s0.pitch_rad)
        turn = math.cos(s0.roll_rad) / slope
        v, w, x, y, yaw = s0.v_mps, s0.omega_rad_s, s0.x_m, s0.y_m, s0.yaw_rad
        rows = []  # per step (t, x, y, yaw, v, omega, a, v*omega): Python floats, one array
        for i in range(steps):
            a = min(max((u_v - v) / lag, -a_lim), a_lim)
            alpha = min(max((u_w - w) / lag, -al_lim), al_lim)
            v1, w1 = v + a * dt, w + alpha * dt
            vm, wm = 0.5 * (v + v1), 0.5 * (w + w1)
            yaw_mid = yaw + 0.5 * wm * turn * dt
            x += vm * slope * math.cos(yaw_mid) * dt
            y += vm * slope * math.sin(yaw_mid) * dt
            yaw += wm * turn * dt
            v, w = v1, w1
            rows.append((s0.t_s + (i + 1) * dt, x, y, yaw, v, w, a, v * w))
        out = np.array(rows).T  # (8, steps)
        if (
            x == s0.x_m
            and y == s0.y_m
            and yaw == s0.yaw_rad
            and all(r[1] == x and r[2] == y and r[3] == yaw for r in rows)
        ):
            # standing still (exactly): the resting pose is the one already solved here
            roll = np.full(steps, s0.roll_rad)
            pitch = np.full(steps, s0.pitch_rad)
            z = np.full(steps, s0.z_m)
            ahead = self._ahead
        else:
            # the planar poses of the steps, then those at ahead_m beyond the last: one solve
            ca, sa = math.cos(yaw), math.sin(yaw)
            ahead_m = self.ahead_m
            poses = np.array(
                [
                    [*(r[1] for r in rows), *(x + d * ca for d in ahead_m)],
                    [*(r[2] for r in rows), *(y + d * sa for d in ahead_m)],
                    [*(r[3] for r in rows), *(yaw for _ in ahead_m)],
                ]
            )
            roll, pitch, z = self._rest(poses)
            ahead = tuple(zip(roll[steps:].tolist(), pitch[steps:].tolist(), strict=True))
            roll, pitch, z = roll[:steps], pitch[:steps], z[:steps]
        finite = np.isfinite(z)
        n = steps if finite.all() else int(np.argmin(finite))
        self._off_map = n < steps
        traj = Trajectory(
            out[0, :n],
            out[1, :n],
            out[2, :n],
            out[3, :n],
            z[:n],
            roll[:n],
            pitch[:n],
            out[4, :n],
            out[5, :n],
            out[6, :n],
            out[7, :n],
            dt,
            self._off_map,
        )
        if n == steps:  # the last state from the floats at hand (what traj.state(n - 1) gives)
            last = rows[-1]
            self._state = VehicleState(
                last[0],
                last[1],
                last[2],
                last[3],
                float(z[-1]),
                float(roll[-1]),
                float(pitch[-1]),
                last[4],
                last[5],
                last[6],
                last[7],
            )
            self._ahead = ahead
        elif n > 0:
            self._state = traj.state(n - 1)
        return traj

    def _rest(self, poses: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(roll, pitch, z) resting at planar poses (3, P): rows x, y, yaw; one solve."""
        cs = np.empty((2, poses.shape[1]))  # cos(yaw), sin(yaw): numpy's, as before
        np.cos(poses[2], out=cs[0])
        np.sin(poses[2], out=cs[1])
        table, hp = self.terrain.kernel_table
        z = kernels.track_heights(poses, cs, self._offsets, self._lat, table, hp)
        pose = self._solver.solve_few(z)
        return pose.roll_rad, pose.pitch_rad, pose.z_m
