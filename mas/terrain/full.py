"""``full`` terrain mode: a rolling local terrain model and the predicted attitude along the
whole sensed corridor (DESIGN.md §3, "The full mode fixes these").

Each cycle:
1. integrate the planar pose (x, y, yaw) and height in odometry coordinates from v, omega and
   the (acceleration-compensated) pitch;
2. level the laser points with the inclinometer attitude and write them into the height grid,
   bridging the strip between consecutive lines (and small gaps along a line), never across
   occlusions or long jumps;
3. fill the footprint, and the blind zone in front while standing (paper assumption 2), with the
   current attitude (FILLED);
4. evaluate the rigid-track resting pose every few cm along the arc of the commanded (or
   current) curvature, ahead to the end of the sensed terrain and behind for reversing;
5. pick at most 8 samples (mas.terrain.selection) and the unknown / sensed / behind distances.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from mas.terrain.config import TerrainConfig
from mas.terrain.corridor import CorridorPoses, PoseEvaluator, arc_poses, path_distances
from mas.terrain.creep import CreepPlanner, creep_reach_m
from mas.terrain.grid import CREPT, HeightGrid, IntArray
from mas.terrain.health import SensorHealth
from mas.terrain.mapping import (
    ANCHOR_MAX_JUMP_M,
    BLIND_ZONE_PLANE_TOL_M,
    anchored_height,
    blind_zone_cells,
    bridge_points,
    check_fits,
    connected_points,
    rotation,
)
from mas.terrain.selection import select_samples
from vehicle.inclinometer import AttitudeCompensator
from vehicle.params import VehicleParams
from vehicle.prediction import SampleFlag, TerrainPrediction, TerrainSample, TerrainStatus

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]


_TURNED_RAD = math.radians(10.0)  # turned in place this far: the blind zone is new ground
# the vehicle on creep-assumed ground, its measured attitude this far from the map's pose
# there: the assumption is refuted (pose errors on sensed ground stay under ~3 degrees)
CREEP_REFUTE_RAD = math.radians(4.0)
_REFUTE_BACK_M = 0.2  # after a refutation the creep waits until the vehicle backed off this far


@dataclass(frozen=True)
class CorridorProfile:
    """Every pose evaluated this cycle (for tests, the console and logs).

    Index 0 is the current pose, then ahead by increasing distance, then behind likewise.
    """

    distance_m: FloatArray  # signed path distance
    roll_rad: FloatArray  # NaN = unknown
    pitch_rad: FloatArray
    flags: NDArray[np.int64]
    x_m: FloatArray  # odometry-frame pose
    y_m: FloatArray
    yaw_rad: FloatArray


@dataclass
class FullStats:
    cycles: int = 0
    lines: int = 0  # cycles with a usable line written
    no_line: int = 0  # cycles without one
    bad_input: int = 0  # non-finite odometry, bad shapes, time going backwards, bad CG height
    recentres: int = 0
    anchored: int = 0  # cycles whose height came from the map
    bridged_points: int = 0
    creep_refuted: int = 0  # cycles whose measured attitude refuted the creep's assumption
    last_status: str = field(default="UNKNOWN")


class FullTerrainModel:
    """The ``full`` mode. Pure: all inputs are arguments, including ``now``."""

    mode = "full"

    def __init__(
        self,
        vehicle: VehicleParams,
        cfg: TerrainConfig | None = None,
        *,
        compensation_tau_s: float | None = None,
    ) -> None:
        self.p = vehicle
        self.cfg = cfg or TerrainConfig()
        c = self.cfg
        self.grid = HeightGrid(c.cell_m, c.window_m)
        self._hw = vehicle.track_width_m / 2.0
        self._poses = PoseEvaluator(
            vehicle.track_length_m,
            c.track_step_m,
            self._hw,
            c.cell_m,
            cg_height_m=vehicle.cg_height_m,
        )
        fx = np.linspace(
            -vehicle.track_length_m / 2,
            vehicle.track_length_m / 2,
            math.ceil(vehicle.track_length_m / (0.7 * c.cell_m)) + 1,
        )
        self._foot_b = np.stack(
            (
                np.concatenate((fx, fx)),
                np.concatenate((np.full(fx.size, self._hw), np.full(fx.size, -self._hw))),
            )
        )  # (2, F): body (x, y) of the cells under both tracks
        check_fits(vehicle, c)
        self._creep = CreepPlanner(
            vehicle.track_length_m,
            self._hw,
            c.cell_m,
            creep_reach_m(vehicle.track_length_m, c.max_ahead_m),
        )
        self._creep_h = 0.0  # poses to evaluate this far ahead for the creep (0: not creeping)
        self._s_m = 0.0  # odometry path length driven (signed)
        self._refuted: tuple[float, float] | None = None  # (path length, yaw) of a refutation
        reach = self.grid.reach_m
        self._r2 = reach * reach  # line points beyond the window are not kept
        # joined columns: about 0.7 cell apart for a 1.2 m wide line of this many points
        self._stride = 1
        self._prev_valid: BoolArray = np.zeros(0, bool)
        self._h_ahead = np.arange(1, int(c.max_ahead_m / c.path_step_m + 1e-9) + 1) * c.path_step_m
        n_back = int(c.max_behind_m / c.behind_step_m + 1e-9)
        self._h_behind = -np.arange(1, n_back + 1) * c.behind_step_m
        self._comp = (
            AttitudeCompensator(compensation_tau_s) if compensation_tau_s is not None else None
        )
        # pose in odometry coordinates
        self.x_m = 0.0
        self.y_m = 0.0
        self.yaw_rad = 0.0
        self.z_m = 0.0
        self._last_t: float | None = None
        self._last_v = 0.0
        self._last_w = 0.0
        self._att: tuple[float, float] | None = None  # last good compensated (roll, pitch)
        self._prev_line: FloatArray | None = None  # last cycle's line, world frame
        self._last_line_t: float | None = None
        self._line_near_m = math.inf  # body x of the current line's nearest point
        self._line_far_h = 0.0  # horizontal reach of the sensed terrain ahead
        self._startup_filled = False
        self._standing = True
        self._yaw_moving = 0.0  # heading when last driving: turning in place since unveils ground
        self.profile: CorridorProfile | None = None
        self.stats = FullStats()

    # ------------------------------------------------------------------ public

    def update(  # noqa: PLR0917 (the per-cycle contract: one positional per input)
        self,
        now: float,
        points_b: FloatArray,
        v_mps: float,
        omega_rad_s: float,
        roll_rad: float,
        pitch_rad: float,
        *,
        path_curvature_per_m: float | None = None,
        reverse: bool | None = None,
        cg_height_m: float | None = None,
        camera: SensorHealth = SensorHealth.OK,
        inclinometer: SensorHealth = SensorHealth.OK,
    ) -> TerrainPrediction:
        """One cycle.

        ``path_curvature_per_m``: curvature of the commanded path (default omega / v);
        ``reverse``: the next motion is backwards (default v < 0); ``cg_height_m``: the live CG
        height for ranking samples; ``camera`` / ``inclinometer``: the drivers' health.
        """
        self.stats.cycles += 1
        if not (math.isfinite(now) and math.isfinite(v_mps) and math.isfinite(omega_rad_s)):
            self.stats.bad_input += 1
            return self._finish(TerrainPrediction.unknown(TerrainStatus.FAULT))
        p = self.p
        if cg_height_m is not None:
            if math.isfinite(cg_height_m) and 0 < cg_height_m <= 5:
                p = p.with_cg_height(cg_height_m)
            else:
                self.stats.bad_input += 1
        dt = 0.0 if self._last_t is None else now - self._last_t
        if dt < 0:
            self.stats.bad_input += 1
            dt = 0.0
        self._last_t = now if self._last_t is None else max(now, self._last_t)

        att = self._attitude(
            now, roll=roll_rad, pitch=pitch_rad, v=v_mps, w=omega_rad_s, health=inclinometer
        )
        self._integrate(dt, v_mps, omega_rad_s, att)
        if self.grid.follow(self.x_m, self.y_m):
            self.stats.recentres += 1
        r_wb = rotation(att[0], att[1], self.yaw_rad) if att is not None else None

        self._standing = abs(v_mps) < self.cfg.standing_speed_mps
        if not self._standing:
            self._yaw_moving = self.yaw_rad
        line = self._usable_line(points_b) if camera == SensorHealth.OK else None
        if r_wb is not None:
            if line is not None and self._should_fill_blind_zone(v_mps):
                self._fill_blind_zone(line, r_wb)
                self._startup_filled = True
            self._write(now, line, r_wb)
        if line is None or r_wb is None:
            self._prev_line = None
            self.stats.no_line += 1
            self._line_near_m = math.inf
            self._line_far_h = max(0.0, self._line_far_h - abs(v_mps) * dt)

        kappa = self._curvature(v_mps, omega_rad_s, path_curvature_per_m)
        going_back = (v_mps < -self.cfg.standing_speed_mps) if reverse is None else reverse
        creeping = (
            r_wb is not None
            and camera == SensorHealth.OK
            and not going_back
            and self._plan_creep(r_wb, kappa, v_mps)
        )
        poses = self._evaluate(kappa)
        if att is not None and self._creep_refuted(att, poses):
            poses = self._evaluate(kappa)
            creeping = False
        pitch_now = att[1] if att is not None else 0.0
        na = poses.h_m.size - 1 - self._h_behind.size
        known = poses.known
        dist = path_distances(poses.h_m, poses.pitch_rad, pitch_now, na)
        ahead_d, sensed_d = _reach(dist[1 : 1 + na], known[1 : 1 + na])
        behind_d, _ = _reach(-dist[1 + na :], known[1 + na :])
        flags = self._flags(poses, dist)
        self.profile = CorridorProfile(
            dist, poses.roll_rad, poses.pitch_rad, flags, poses.x_m, poses.y_m, poses.yaw_rad
        )

        current = self._current(att, poses)
        samples: tuple[TerrainSample, ...] = ()
        if current is not None:
            samples = select_samples(
                p,
                current,
                dist,
                poses.roll_rad,
                pitch_rad=poses.pitch_rad,
                flags=flags,
                v_mps=v_mps,
                reverse=going_back,
                reach_ahead_m=ahead_d,
                reach_behind_m=behind_d,
            )
        status = self._status(now, camera, inclinometer, att, ahead_d)
        if status == TerrainStatus.OK and (creeping or _creep_in_reach(dist, poses, na, ahead_d)):
            # known only thanks to the creep: crawl, and go on crawling while the reachable
            # corridor rests on what it assumed (it is no measurement, however far it lets
            # the vehicle see): at speed the CG would leave the sensed ground it relies on
            status = TerrainStatus.UNKNOWN
        return self._finish(TerrainPrediction(status, samples, ahead_d, sensed_d, behind_d))

    @property
    def pose(self) -> tuple[float, float, float, float]:
        """(x, y, yaw, z) of the vehicle in odometry coordinates."""
        return self.x_m, self.y_m, self.yaw_rad, self.z_m

    # ------------------------------------------------------------------ steps

    def _finish(self, pred: TerrainPrediction) -> TerrainPrediction:
        self.stats.last_status = pred.status.name
        return pred

    def _attitude(
        self,
        now: float,
        *,
        roll: float,
        pitch: float,
        v: float,
        w: float,
        health: SensorHealth,
    ) -> tuple[float, float] | None:
        if health != SensorHealth.OK or not (math.isfinite(roll) and math.isfinite(pitch)):
            if self._comp is not None:
                self._comp.reset()
            return None
        if self._comp is not None:
            roll, pitch = self._comp.update(now, roll, pitch, v, w)
        self._att = (roll, pitch)
        return roll, pitch

    def _integrate(self, dt: float, v: float, w: float, att: tuple[float, float] | None) -> None:
        if dt > 0:
            ds = 0.5 * (self._last_v + v) * dt
            dyaw = 0.5 * (self._last_w + w) * dt
            pitch = (att or self._att or (0.0, 0.0))[1]
            self._s_m += ds
            dh = ds * math.cos(pitch)
            heading = self.yaw_rad + 0.5 * dyaw
            self.x_m += dh * math.cos(heading)
            self.y_m += dh * math.sin(heading)
            self.z_m -= ds * math.sin(pitch)  # positive pitch is nose down: forward descends
            self.yaw_rad = math.remainder(self.yaw_rad + dyaw, math.tau)
        self._last_v, self._last_w = v, w

    def _anchor_height(self, r_wb: FloatArray, idx: IntArray) -> None:
        """Set the vehicle's height from the map under its tracks (mapping.anchored_height)."""
        z = anchored_height(self.grid, r_wb, idx, self._foot_b)
        if z is not None and abs(z - self.z_m) < ANCHOR_MAX_JUMP_M:
            self.stats.anchored += 1
            self.z_m = z

    def _usable_line(self, points_b: FloatArray) -> tuple[FloatArray, BoolArray] | None:
        """The points and their valid rows, or None when there are too few."""
        pts = np.asarray(points_b, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            if pts.size:
                self.stats.bad_input += 1
            return None
        # finite and within the grid's reach in one test (NaN and inf compare False)
        valid = pts[:, 0] * pts[:, 0] + pts[:, 1] * pts[:, 1] + pts[:, 2] * pts[:, 2] < self._r2
        valid = connected_points(pts, valid)
        if int(np.count_nonzero(valid)) < self.cfg.min_line_points:
            return None
        return pts, valid

    def _write(
        self, now: float, line: tuple[FloatArray, BoolArray] | None, r_wb: FloatArray
    ) -> None:
        """This cycle's grid writes: the footprint (FILLED), then the bridged strip, then the
        measured points. The footprint's cells first set the vehicle's height."""
        grid = self.grid
        foot_xy = r_wb[:2, :2] @ self._foot_b
        foot_idx = grid.index(foot_xy[0] + self.x_m, foot_xy[1] + self.y_m)
        self._anchor_height(r_wb, foot_idx)
        if self._standing and (not self._startup_filled or self._turned_in_place()):
            # it rests there, so never-sensed cells under the tracks (at start-up, after
            # turning in place) take its plane. Otherwise they are holes the line jumped over:
            # the tracks may span them in the air (on twisted ground a corner hangs 10 cm above
            # the ground), so the plane is only an upper bound there and would prop poses up.
            grid.write_filled(foot_idx, r_wb[2, :2] @ self._foot_b + self.z_m)
        if line is None:
            return
        line_b, valid = line
        world = line_b @ r_wb.T
        world += np.array([self.x_m, self.y_m, self.z_m])
        meas = world[valid]
        bridged = bridge_points(
            self._prev_line,
            self._prev_valid,
            world,
            valid,
            stride=self._stride,
            cfg=self.cfg,
            up=r_wb[:, 2],
        )
        self.stats.bridged_points += bridged.shape[0]
        nb = bridged.shape[0]
        if nb:
            idx = grid.index(
                np.concatenate((bridged[:, 0], meas[:, 0])),
                np.concatenate((bridged[:, 1], meas[:, 1])),
            )
            grid.write_bridged(idx[:nb], bridged[:, 2])
            grid.write_measured(idx[nb:], meas[:, 2])
        else:
            grid.write_measured(grid.index(meas[:, 0], meas[:, 1]), meas[:, 2])
        self._prev_line = world
        self._prev_valid = valid
        self._last_line_t = now
        self.stats.lines += 1
        xb = line_b[valid, 0]
        yb = line_b[valid, 1]
        span = float(yb.max() - yb.min())
        self._stride = max(1, int(0.7 * self.cfg.cell_m * (xb.size - 1) / max(span, 1e-6)))
        self._line_near_m = float(xb.min())
        # how far ahead the corridor is sensed: the line between (and just outside) the tracks;
        # its ends can reach metres away on a side slope, which says nothing about the path
        central = xb[np.abs(yb) <= self._hw + 0.1]
        far = float(central.max()) if central.size else float(xb.max())
        self._line_far_h = far * math.cos((self._att or (0.0, 0.0))[1])

    def _fill(self, r_wb: FloatArray, xb: FloatArray, yb: FloatArray) -> None:
        """Never-sensed cells at body (xb, yb) take the current contact plane (Z_b = 0)."""
        x = self.x_m + r_wb[0, 0] * xb + r_wb[0, 1] * yb
        y = self.y_m + r_wb[1, 0] * xb + r_wb[1, 1] * yb
        z = self.z_m + r_wb[2, 0] * xb + r_wb[2, 1] * yb
        self.grid.write_filled(self.grid.index(x, y), z)

    def _should_fill_blind_zone(self, v: float) -> bool:
        mode = self.cfg.blind_zone_fill
        if mode == "off":
            return False
        if not self._startup_filled:
            return True
        # Standing after turning in place: the ground between the tracks and the line on the new
        # heading was never in front of the laser. Standing after driving on, it was: what is
        # still unknown there is a hole the line jumped over, not a blind zone.
        return (
            mode == "standing" and abs(v) < self.cfg.standing_speed_mps and self._turned_in_place()
        )

    def _turned_in_place(self) -> bool:
        return abs(math.remainder(self.yaw_rad - self._yaw_moving, math.tau)) > _TURNED_RAD

    def _fill_blind_zone(self, line: tuple[FloatArray, BoolArray], r_wb: FloatArray) -> None:
        """Paper assumption 2: the unseen ground between the tracks and the line is as the
        vehicle's own contact plane.

        At start-up that is the paper's assumption as written. Later (standing, after turning
        in place) only where the line itself lies on that plane: a line that landed below it
        jumped over a drop (a ditch, a crest, a step down), and what it jumped over is a hole,
        never assumed flat."""
        tol = BLIND_ZONE_PLANE_TOL_M if self._startup_filled else None
        xb, yb = blind_zone_cells(
            line[0], line[1], self.p.track_length_m, self.cfg.cell_m, plane_tol_m=tol
        )
        if xb.size:
            self._fill(r_wb, xb, yb)

    def _plan_creep(self, r_wb: FloatArray, kappa: float, v: float) -> bool:
        """The creep (mas.terrain.creep): True when it fills this cycle."""
        self._creep_h = 0.0
        c = self.cfg
        if not c.creep or abs(v) > c.creep_speed_mps or self._creep_blocked():
            return False
        half = self.p.track_length_m / 2.0
        f = self._creep.ground_end(self.grid, self.x_m, self.y_m, self.yaw_rad, kappa)
        if f.kind in ("none", "blocked") or f.end_m - half >= c.creep_trigger_m:
            return False
        if f.kind == "frontier" and self._creep.frontier_rises(
            self.grid, self.pose, r_wb, kappa, f, tol_m=BLIND_ZONE_PLANE_TOL_M
        ):
            return False  # the line ends on a rising face: the ground behind it is unbounded
        self._creep.span(self.grid, self.pose, kappa, f)
        if f.kind == "span":
            self._creep_h = f.end_m + half
            return True
        cg_end = f.end_m - c.creep_cg_margin_m
        if cg_end <= 0.0:
            return False
        self._creep.fill(self.grid, self.pose, r_wb, kappa, cg_end + half)
        self._creep_h = cg_end
        return True

    def _creep_refuted(self, att: tuple[float, float], poses: CorridorPoses) -> bool:
        """The inclinometer against the creep's assumption: the vehicle stands on ground the
        creep assumed, and the attitude the map gives it there differs from the measured one by
        more than CREEP_REFUTE_RAD. Then the assumption was wrong (the creep holds only if the
        vehicle rests as it did, whatever is beyond): every CREPT cell is forgotten, so the
        corridor ends at the sensed ground and the supervisor stops, and the creep stays off
        until the vehicle has backed off or turned (``_creep_blocked``). A side slope whose
        downhill ground the line never showed rolled the robot over at a crawl this way."""
        if not poses.crept[0]:
            return False
        err = max(abs(float(poses.roll_rad[0]) - att[0]), abs(float(poses.pitch_rad[0]) - att[1]))
        if not err > CREEP_REFUTE_RAD:  # NaN (unknown under the vehicle): no evidence either way
            return False
        self.grid.forget(CREPT)
        self._refuted = (self._s_m, self.yaw_rad)
        self.stats.creep_refuted += 1
        return True

    def _creep_blocked(self) -> bool:
        """After a refutation, no creep until the vehicle has backed off or turned."""
        if self._refuted is None:
            return False
        s0, yaw0 = self._refuted
        moved_back = self._s_m < s0 - _REFUTE_BACK_M
        if moved_back or abs(math.remainder(self.yaw_rad - yaw0, math.tau)) > _TURNED_RAD:
            self._refuted = None
            return False
        return True

    def _curvature(self, v: float, w: float, commanded: float | None) -> float:
        limit = 1.0 / self._hw  # tighter than pivoting about one track is not a path
        if commanded is not None and math.isfinite(commanded):
            k = commanded
        elif abs(v) > self.cfg.standing_speed_mps:
            k = w / v
        else:
            k = 0.0
        return max(-limit, min(limit, k))

    def _evaluate(self, kappa: float) -> CorridorPoses:
        reach = self._line_far_h - self.p.track_length_m / 2.0 + 2 * self.cfg.path_step_m
        reach = max(reach, self._creep_h + self.cfg.path_step_m)
        na = int(np.searchsorted(self._h_ahead, max(reach, self.cfg.path_step_m), side="right"))
        h = np.concatenate(([0.0], self._h_ahead[:na], self._h_behind))
        x, y, yaw = arc_poses(self.x_m, self.y_m, self.yaw_rad, kappa, h)
        return self._poses.evaluate(self.grid, x_m=x, y_m=y, yaw_rad=yaw, h_m=h)

    def _flags(self, poses: CorridorPoses, dist: FloatArray) -> NDArray[np.int64]:
        out_of_view = (dist > 0) & (poses.h_m < self._line_near_m - self.p.track_length_m / 2.0)
        flags = out_of_view * int(SampleFlag.REMEMBERED)
        flags += (dist < 0) * int(SampleFlag.BEHIND)
        flags += poses.filled * int(SampleFlag.FILLED)
        return flags

    def _current(
        self, att: tuple[float, float] | None, poses: CorridorPoses
    ) -> TerrainSample | None:
        if att is not None:
            return TerrainSample(0.0, att[0], att[1], SampleFlag.CURRENT)
        roll, pitch = float(poses.roll_rad[0]), float(poses.pitch_rad[0])
        if math.isfinite(roll) and math.isfinite(
            pitch
        ):  # no inclinometer: the remembered footprint
            return TerrainSample(0.0, roll, pitch, SampleFlag.CURRENT | SampleFlag.REMEMBERED)
        return None

    def _status(
        self,
        now: float,
        camera: SensorHealth,
        inclinometer: SensorHealth,
        att: tuple[float, float] | None,
        ahead_m: float,
    ) -> TerrainStatus:
        if SensorHealth.FAULT in (camera, inclinometer):
            return TerrainStatus.FAULT
        if SensorHealth.STALE in (camera, inclinometer):
            return TerrainStatus.STALE
        if att is None:
            return TerrainStatus.FAULT  # the inclinometer says OK but sends no finite attitude
        if self._last_line_t is None or now - self._last_line_t > self.cfg.line_dropout_s:
            return TerrainStatus.UNKNOWN
        if ahead_m <= 0:
            return TerrainStatus.UNKNOWN
        return TerrainStatus.OK


def _creep_in_reach(dist: FloatArray, poses: CorridorPoses, na: int, ahead_m: float) -> bool:
    """True when a known pose ahead, within the contiguously known reach, rests on ground the
    creep assumed (CREPT)."""
    crept = poses.crept[1 : 1 + na]
    if not crept.any():
        return False
    near = dist[1 : 1 + na] <= ahead_m + 1e-9
    return bool(np.any(crept & near & poses.known[1 : 1 + na]))


_MAX_POSE_GAP = 3  # unknown poses in a row between known ones that do not end the known reach


def _reach(dist: FloatArray, known: BoolArray) -> tuple[float, float]:
    """(contiguously known distance from the vehicle, farthest known distance) along one side,
    whose poses are in order of increasing distance.

    Up to _MAX_POSE_GAP unknown poses between known ones (15 cm of travel) do not break the
    reach: they are the poses whose front or rear sample lands in a hole the laser skipped,
    while the poses either side, whose tracks span it, are known. The vehicle's own pose (where
    it stands) counts as the known pose before the first."""
    k = known.tolist()
    if not k:
        return 0.0, 0.0
    d = dist.tolist()
    far = max((di for di, ki in zip(d, k, strict=True) if ki), default=0.0)
    last = -1  # index of the last pose of the contiguous reach (-1: where the vehicle stands)
    gap = 0
    for i, ki in enumerate(k):
        if ki:
            last, gap = i, 0
        else:
            gap += 1
            if gap > _MAX_POSE_GAP:
                break
    return (d[last] if last >= 0 else 0.0), far
