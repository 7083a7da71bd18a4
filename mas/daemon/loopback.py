"""Loopback mode (``mas run --sim SCENARIO``): the simulated world in real time, behind the MAS's
real drivers (DESIGN.md §1: the same code path as on the robot; only the driver behind each
interface differs).

- The world (``sim.world.SimWorld``) is advanced by a task every motor period (whole steps of
  the scenario's motor model), on the loop clock (world time = loop time - start, no drift): the vehicle
  follows the speeds the *motor controller emulator* actually runs, so the real RoboteQ
  driver, the MAS watchdog and the emulator's own ``^RWD`` are all in the loop.
- Motors: ``sim.emulators.motor_controller.PtyMotorController`` on a pty; the MAS opens its
  real RoboteQ driver on the pty's path.
- Inclinometer: ``sim.emulators.inclinometer.InclinometerEmulator`` (3DM-GX1 or MIP) on a pty,
  fed with the world's simulated inclinometer reading; the MAS's real driver reads it.
- Camera: ``mas.camera.SimSource`` rendering the world at the current true pose. Its capture
  thread hands the pose to a renderer in a child process (``mas.daemon.render_process``) and
  waits for the image, as a real camera's thread waits in the kernel: the 1.5-2 ms of rendering
  never holds the MAS's interpreter.
- The scenario's ``[[fault]]``s on the world's clock: ``camera_stall`` (the renderer returns
  None), ``imu_unplug`` (the emulator's pty master closes; it replugs when the fault ends),
  ``link_drop`` (``link_blocked()``: the UDP adapter drops everything both ways).
- The referee ends the run: on a turnover or leaving the map, ``ended`` is set (the daemon
  stops the motors, writes the report and exits 0).
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import tempfile
import time
from collections import deque
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import structlog
from numpy.typing import NDArray

from mas.config import MasConfig
from mas.core import MasCore
from mas.daemon.render_process import RenderProcess
from mas.inclinometer.mount import Mount
from sim.emulators.inclinometer import InclinometerEmulator
from sim.emulators.motor_controller import PtyMotorController
from sim.report import RunOutcome
from sim.scenario import Scenario
from sim.world import SimWorld

log = structlog.get_logger(__name__)

IMU_RATE_HZ = 100.0  # the 3DM-GX1's continuous output rate used here
# the simulated camera exposes this long before each cycle deadline: rendering takes 1.5-2 ms,
# and the frame must be ready before the scheduler starts spinning (2 ms before the deadline)
EXPOSURE_LEAD_S = 0.006
STANDSTILL_MPS = 1e-3


@dataclass(frozen=True)
class StopRecord:
    """One watchdog stop, on the world's truth: from the last accepted command to standstill."""

    t_s: float  # world time of the last accepted command
    v_mps: float  # true speed then
    distance_m: float  # travelled from then until standstill


class Loopback:
    def __init__(self, scenario: Scenario, *, period_s: float = 0.02) -> None:
        self.scenario = scenario
        self.world = SimWorld(scenario, render=True)
        self.step_s = scenario.motor.step_s
        # the task wakes every period_s and drives the whole steps due (a call costs about the
        # same for one step or two, and the referee judges every step either way)
        self.period_s = max(period_s, self.step_s)
        self._dir = tempfile.TemporaryDirectory(prefix="mas-sim-")
        self.motors: PtyMotorController | None = None
        self.imu: InclinometerEmulator | None = None
        self.ended = asyncio.Event()
        self._t0: float | None = None
        self._steps = 0
        self._unplugged_by_fault = False
        self._channels = (1, 2)
        self._geometry: Any = None
        self._history: deque[tuple[float, float, float]] = deque(maxlen=1024)  # (t, dist, v)
        self._timing: list[tuple[float, float, float]] = []  # stops being timed (ref, d0, v0)
        self.stops: list[StopRecord] = []
        self.drive_calls = 0
        self.renderer: RenderProcess | None = None
        self._exposure_period_s: float | None = None  # the camera's frames follow the cycle
        self._render_failure_logged = False

    # --- set-up --------------------------------------------------------------------------------

    async def start(self, cfg: MasConfig) -> MasConfig:
        """Start the emulators; the MAS config with the simulated devices behind its drivers."""
        d = Path(self._dir.name)
        self.motors = PtyMotorController(symlink=d / "roboteq")
        await self.motors.start()
        mount = Mount(cfg.inclinometer.mount)
        world = self.world
        self.imu = InclinometerEmulator(
            lambda: (*world.tilt.read(), world.state.yaw_rad),
            protocol=cfg.inclinometer.protocol,
            mount=mount,
            rate_hz=IMU_RATE_HZ,
            seed=self.scenario.seed,
            link=d / "inclinometer",
        )
        await self.imu.start()
        # The emulator answers from the same event loop as the driver, so a busy cycle delays
        # its replies: allow 200 ms where a real controller gets 50 ms (a timeout would latch
        # a motor fault that says nothing about the MAS).
        motors = replace(
            cfg.motors,
            backend="roboteq",
            port=self.motors.port,
            reply_timeout_ms=max(cfg.motors.reply_timeout_ms, 200),
        )
        self._channels = (motors.left_channel, motors.right_channel)
        self._geometry = motors.geometry(self.scenario.vehicle.track_width_m)
        r = self.scenario.render
        fps = max(cfg.camera.fps, 1.0 / cfg.link.cycle_period_s)  # a new frame every cycle
        if math.isclose(fps * cfg.link.cycle_period_s, 1.0):
            self._exposure_period_s = cfg.link.cycle_period_s
        camera = replace(
            cfg.camera, backend="sim", fps=fps, width_px=r.width_px, height_px=r.height_px
        )
        inclinometer = replace(cfg.inclinometer, backend="sim", port=self.imu.path)
        return replace(
            cfg,
            vehicle=self.scenario.vehicle,
            motors=motors,
            camera=camera,
            inclinometer=inclinometer,
        )

    def attach(self, core: MasCore) -> None:
        """One camera model on both sides of the simulated lens (as the virtual-time runner)."""
        r = self.scenario.render
        assert self.world.camera is not None
        head = core.head_for(r.width_px, r.height_px)
        self.world.camera.head = head
        if self.renderer is None:
            self.renderer = RenderProcess(self.scenario, head)

    # --- what the drivers see ------------------------------------------------------------------

    def render(self, now: float) -> NDArray[np.uint8] | None:
        """The camera's frame (called from the capture thread); None during camera_stall."""
        del now  # the frame shows the world as it is now
        world = self.world
        if "camera_stall" in world.faults():
            return None
        if self.renderer is None:  # not attached to a core (tests of the world alone)
            frame = world.camera_frame()
            return None if frame is None else frame.image
        self._wait_for_exposure()
        image = self.renderer.render(world.state)
        if image is None and not self._render_failure_logged:
            self._render_failure_logged = True
            log.error("sim camera: renderer process failed", reason=self.renderer.failed)
        return image

    def _wait_for_exposure(self) -> None:
        """One frame per cycle, exposed EXPOSURE_LEAD_S before the cycle's deadline, as a camera
        triggered by the robot's clock would be: the frame is fresh when the cycle reads it,
        and the renderer's CPU time (a loopback-only load) stays out of the window in which
        the cycle computes and its packet is answered. A free-running phase put it anywhere."""
        t0, period = self._t0, self._exposure_period_s
        if t0 is None or period is None:
            return
        now = time.monotonic()  # the event loop's clock
        k = math.ceil((now - t0 + EXPOSURE_LEAD_S) / period - 1e-9)
        delay = t0 + k * period - EXPOSURE_LEAD_S - now
        if 0.0 < delay < period:
            time.sleep(delay)

    def link_blocked(self) -> bool:
        return not self.world.link_up

    # --- the world in real time ----------------------------------------------------------------

    async def run(self, t0: float) -> None:
        """Advance the world on the loop clock until it ends (turnover, off-map) or is cancelled.

        The steps run half a period after the sensing cycle's deadlines (which are at t0 +
        k * T_s): the physics a real robot does not compute stays out of the few milliseconds
        in which the cycle computes, its packet is answered and the answer goes to the motors.
        The world is driven to the loop clock whatever the phase."""
        loop = asyncio.get_running_loop()
        self._t0 = t0
        i = 0
        while not self.world.ended:
            i += 1
            delay = t0 + (i - 0.5) * self.period_s - loop.time()
            if delay > 0:
                await asyncio.sleep(delay)
            self.advance(loop.time())
        log.warning(
            "simulated run ended",
            end_reason=self.world.end_reason,
            turnover_kind=self.world.referee.turnover_kind,
            t_s=round(self.world.now, 3),
        )
        self.ended.set()

    def advance(self, now: float) -> None:
        """Drive the world up to ``now`` with the speeds the motor emulator runs."""
        assert self._t0 is not None and self.motors is not None
        due = math.floor((now - self._t0) / self.step_s + 1e-9) - self._steps
        if due < 1 or self.world.ended:
            return
        model = self.motors.model
        model.advance(now)
        rpm = model.actual_rpm
        left, right = rpm[self._channels[0] - 1], rpm[self._channels[1] - 1]
        v, w = self._geometry.twist(left, right)
        self.world.drive(v, w, due * self.step_s)
        self.drive_calls += 1
        self._steps += due
        self._after_step()

    def _after_step(self) -> None:
        world = self.world
        st = world.state
        t = self.loop_time(world.now)
        self._history.append((t, world.distance_m, st.v_mps))
        self._time_stops(t, st.v_mps)
        unplug = "imu_unplug" in world.faults()
        if self.imu is not None:
            if unplug and self.imu.port.plugged:
                log.warning("sim fault: inclinometer unplugged", t_s=round(world.now, 3))
                self.imu.unplug()
                self._unplugged_by_fault = True
            elif not unplug and self._unplugged_by_fault:
                log.info("sim fault over: inclinometer plugged back in", t_s=round(world.now, 3))
                self.imu.replug()
                self._unplugged_by_fault = False

    def loop_time(self, world_t_s: float) -> float:
        assert self._t0 is not None
        return self._t0 + world_t_s

    # --- stop distances ------------------------------------------------------------------------

    def note_watchdog_stop(self, ref_t: float) -> None:
        """A watchdog trip whose last accepted command was at loop time ``ref_t``: measure the
        distance the vehicle travels from then until it stands still."""
        d0, v0 = self._truth_at(ref_t)
        self._timing.append((ref_t, d0, v0))

    def _truth_at(self, t: float) -> tuple[float, float]:
        best = (self.world.distance_m, self.world.state.v_mps)
        for ht, d, v in reversed(self._history):
            best = (d, v)
            if ht <= t:
                break
        return best

    def _time_stops(self, t: float, v: float) -> None:
        if not self._timing or abs(v) > STANDSTILL_MPS:
            return
        for ref, d0, v0 in self._timing:
            self.stops.append(
                StopRecord(
                    round(ref - (self._t0 or 0.0), 4),
                    round(v0, 4),
                    round(self.world.distance_m - d0, 4),
                )
            )
        self._timing.clear()
        del t

    # --- truth and teardown --------------------------------------------------------------------

    def truth(self) -> dict[str, Any]:
        st = self.world.state
        ar, ap = self.world.truth_ahead()

        def f(x: float) -> float | None:
            return round(float(x), 6) if math.isfinite(x) else None

        return {
            "t_s": f(st.t_s),
            "x_m": f(st.x_m),
            "y_m": f(st.y_m),
            "yaw_rad": f(st.yaw_rad),
            "z_m": f(st.z_m),
            "roll_rad": f(st.roll_rad),
            "pitch_rad": f(st.pitch_rad),
            "v_mps": f(st.v_mps),
            "omega_rad_s": f(st.omega_rad_s),
            "a_mps2": f(st.a_mps2),
            "vw_mps2": f(st.vw_mps2),
            "true_roll_dtr_rad": f(ar),
            "true_pitch_dtr_rad": f(ap),
            "faults": sorted(self.world.faults()),
        }

    def outcome(self, reason: str) -> RunOutcome:
        return self.world.finish(reason)  # type: ignore[arg-type]

    async def close(self) -> None:
        if self.renderer is not None:
            await asyncio.to_thread(self.renderer.close)
            self.renderer = None
        if self.imu is not None:
            with contextlib.suppress(Exception):
                await self.imu.stop()
        if self.motors is not None:
            with contextlib.suppress(Exception):
                await self.motors.close()
        self._dir.cleanup()
