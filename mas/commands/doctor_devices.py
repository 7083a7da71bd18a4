"""The robot's device checks for ``mas doctor``: camera, inclinometer, motor controller, and
the timing budget on a real (or rendered) frame. Each is read-only: nothing is configured,
nothing moves (the motor controller gets one ``?FID`` query and nothing else)."""

from __future__ import annotations

import asyncio
import contextlib
import errno
import math
import os
import stat
import time
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from common.doctor import CheckResult, device_users, failed, in_thread, is_mas, passed
from mas.config import MasConfig

if TYPE_CHECKING:
    from mas.camera.source import FrameSource

GROUP_FIX = {
    "video": "add the user to the video group (`sudo usermod -aG video $USER`, log in again) "
    "or install deploy/99-turnover-guard.rules",
    "dialout": "add the user to the dialout group (`sudo usermod -aG dialout $USER`, log in "
    "again) or install deploy/99-turnover-guard.rules",
}
CAMERA_OPEN_TIMEOUT_S = 5.0
CAMERA_SAMPLE_S = 1.0
SERIAL_REPLY_TIMEOUT_S = 1.0


def device_node_problem(path: str, group: str, what: str, fix_missing: str) -> CheckResult | None:
    """A failed result if ``path`` is missing or not readable and writable, else None."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return failed(what, f"{path} does not exist", fix_missing)
    except OSError as e:
        return failed(what, f"{path}: {e.strerror}", fix_missing)
    if not stat.S_ISCHR(st.st_mode):
        return failed(what, f"{path} is not a device node", fix_missing)
    if not os.access(path, os.R_OK | os.W_OK):
        mode = stat.filemode(st.st_mode)
        return failed(what, f"{path} is {mode}, not read-write for this user", GROUP_FIX[group])
    return in_use(path, what)


def in_use(path: str, what: str) -> CheckResult | None:
    """A result instead of a probe when another process has the device open: probing a port
    the running MAS reads would steal its bytes (and its samples) for a moment."""
    users = device_users(path)
    if not users:
        return None
    pid, cmd = users[0]
    if is_mas(cmd):
        return passed(
            what,
            f"{path} is in use by the running MAS (pid {pid}); not probed, so it stays "
            "undisturbed (stop the MAS to check the device itself)",
        )
    return failed(
        what,
        f"{path} is in use by {cmd[:60]} (pid {pid})",
        f"close that program (`fuser -v {path}`; ModemManager: `sudo systemctl stop "
        "ModemManager`), the MAS needs the device to itself",
    )


class MasDevices:
    """Checks that share what they found (the camera's frame feeds the timing check)."""

    def __init__(self, cfg: MasConfig) -> None:
        self.cfg = cfg
        self.frame: NDArray[np.uint8] | None = None

    # ------------------------------------------------------------------ camera

    async def camera(self) -> list[CheckResult]:
        cam = self.cfg.camera
        if cam.backend == "sim":
            return [passed("camera", "backend 'sim': the simulator renders the frames")]
        if cam.backend == "v4l2":
            from mas.camera.v4l2 import device_path

            path = device_path(cam.device)
            problem = device_node_problem(
                path,
                "video",
                "camera",
                "plug the camera in; list cameras with `v4l2-ctl --list-devices` and set "
                "[camera] device (a stable /dev/v4l/by-id/... path is best)",
            )
            if problem is not None:
                return [problem]
        elif not os.path.isfile(cam.device):
            return [
                failed(
                    "camera",
                    f"backend 'file': {cam.device} does not exist",
                    "set [camera] device to the recording's path",
                )
            ]
        return await self._camera_frames()

    async def _camera_frames(self) -> list[CheckResult]:
        from mas.camera import CameraError, open_camera

        cam = self.cfg.camera
        try:
            source = await in_thread(lambda: _started(open_camera(cam)), CAMERA_OPEN_TIMEOUT_S)
        except TimeoutError:
            return [
                failed(
                    "camera",
                    f"{cam.device}: opening took over {CAMERA_OPEN_TIMEOUT_S:g} s",
                    "the driver hangs: replug the camera, check `dmesg` for USB errors",
                )
            ]
        except CameraError as e:
            text = str(e)
            fix = text.split("Fix: ", 1)[1] if "Fix: " in text else "see the detail"
            return [failed("camera", text.split(". Fix: ", maxsplit=1)[0], fix)]
        try:
            times, shapes, self.frame = await in_thread(
                lambda: _sample(source), CAMERA_SAMPLE_S + 3.0
            )
        finally:
            await in_thread(source.close, 5.0)
        opened = passed("camera", f"{cam.device} opens ({cam.backend})")
        if len(times) < 2:
            return [
                opened,
                failed(
                    "camera_frames",
                    f"{len(times)} frames in {CAMERA_SAMPLE_S:g} s",
                    f"the camera opens but does not stream: check `v4l2-ctl -d {cam.device} "
                    "--list-formats-ext` for the configured format and size",
                ),
            ]
        rate = (len(times) - 1) / (times[-1] - times[0])
        h, w = shapes[-1]
        want = (cam.width_px, cam.height_px)
        cycle_hz = 1.0 / self.cfg.link.cycle_period_s
        detail = f"{w}x{h} at {rate:.1f} fps (configured {want[0]}x{want[1]} at {cam.fps:g} fps)"
        if (w, h) != want:
            return [
                opened,
                failed(
                    "camera_frames",
                    detail,
                    f"the camera has no {want[0]}x{want[1]} mode in {cam.fourcc or 'its'} "
                    f"format (`v4l2-ctl -d {cam.device} --list-formats-ext`): set [camera] "
                    "width_px/height_px to one it offers, then recalibrate the intrinsics",
                ),
            ]
        if rate < 0.8 * min(cam.fps, 1000.0) or rate < cycle_hz:
            return [
                opened,
                failed(
                    "camera_frames",
                    detail,
                    "too slow: a manual exposure longer than 1/fps caps the rate (lower "
                    "[camera] exposure_value), or the format cannot do it (try fourcc MJPG); "
                    f"at least {cycle_hz:g} fps (1/T_s) is needed",
                ),
            ]
        return [opened, passed("camera_frames", detail)]

    # ------------------------------------------------------------------ inclinometer

    async def inclinometer(self) -> CheckResult:
        from common.cli import UsageError
        from mas.calibrate.readings import port_config, read_samples
        from mas.inclinometer.mount import Mount

        imu = self.cfg.inclinometer
        if imu.backend == "sim":
            return passed("inclinometer", "backend 'sim': the pty emulator (loopback)")
        problem = device_node_problem(
            imu.port,
            "dialout",
            "inclinometer",
            "plug the inclinometer in, check [inclinometer] port (`ls -l /dev/serial/by-id/`), "
            "or install deploy/99-turnover-guard.rules for the /dev/inclinometer link",
        )
        if problem is not None:
            return problem
        try:
            samples = await read_samples(port_config(imu, None), 0.3, connect_timeout_s=2.0)
        except UsageError as e:
            return failed(
                "inclinometer",
                str(e).split(": check")[0],
                f"check the cable, [inclinometer] protocol ({imu.protocol}), mode ({imu.mode}) "
                f"and baud ({imu.baud}); the 3DM-GX1 talks 38400 8N1",
            )
        if not samples:
            return failed(
                "inclinometer",
                f"{imu.port}: one reading, then silence",
                "the device stops streaming: check its power and cable",
            )
        roll, pitch = Mount(imu.mount).to_body(samples[-1][1])
        return passed(
            "inclinometer",
            f"{imu.port}: {len(samples)} valid {imu.protocol} readings in 0.3 s; now roll "
            f"{math.degrees(roll):+.2f}, pitch {math.degrees(pitch):+.2f} deg in {{B}}",
        )

    # ------------------------------------------------------------------ motor controller

    async def motor_controller(self) -> CheckResult:
        motors = self.cfg.motors
        if motors.backend == "sim":
            return passed("motor_controller", "backend 'sim': the simulator drives the tracks")
        problem = device_node_problem(
            motors.port,
            "dialout",
            "motor_controller",
            "check the controller's USB cable and power (`ls -l /dev/serial/by-id/`), install "
            "deploy/99-turnover-guard.rules for /dev/roboteq, or set [motors] port",
        )
        if problem is not None:
            return problem
        try:
            firmware, echo = await query_firmware(motors.port, motors.baud)
        except OSError as e:
            fix = (
                "close the other program using it (Roborun, a terminal, ModemManager)"
                if e.errno == errno.EBUSY
                else "check the device and [motors] port"
            )
            return failed("motor_controller", f"cannot open {motors.port}: {e}", fix)
        if firmware is None:
            heard = "only its own echo" if echo else "nothing"
            return failed(
                "motor_controller",
                f"{motors.port}: ?FID got {heard} within {SERIAL_REPLY_TIMEOUT_S:g} s",
                f"not a RoboteQ, still booting, or the wrong baud rate ([motors] baud = "
                f"{motors.baud}; RoboteQ USB/RS232 use 115200 8N1)",
            )
        return passed(
            "motor_controller",
            f"{motors.port}: firmware {firmware!r} (echo {'on' if echo else 'off'})",
        )

    # ------------------------------------------------------------------ timing budget

    async def timing(self) -> CheckResult:
        cfg = self.cfg
        frame, source = self.frame, "a camera frame"
        if frame is None:
            frame, source = _rendered_frame(cfg), "a rendered frame"
        stats = await in_thread(lambda: measure_cycle(cfg, frame), 20.0)
        ts_ms = cfg.link.cycle_period_s * 1e3
        p50, p99 = stats
        h, w = frame.shape
        detail = (
            f"T_a (laser line + triangulation + both terrain models) p50 {p50:.1f} ms, p99 "
            f"{p99:.1f} ms on {source} ({w}x{h}); T_s = {ts_ms:.0f} ms leaves "
            f"{ts_ms - p99:.0f} ms for 2 T_d (eq 1)"
        )
        if p99 > 0.5 * ts_ms:
            return failed(
                "timing_budget",
                detail,
                "the cycle needs over half of T_s: lower [camera] width_px/height_px, raise "
                "[link] cycle_period_s, stop other load, or install "
                "deploy/mas.service.d/realtime.conf",
            )
        return passed("timing_budget", detail)


def _started(source: FrameSource) -> FrameSource:
    source.start()
    return source


def _sample(
    source: FrameSource,
) -> tuple[list[float], list[tuple[int, ...]], NDArray[np.uint8] | None]:
    """Capture times and shapes of the frames delivered during CAMERA_SAMPLE_S, and the last."""
    times: list[float] = []
    shapes: list[tuple[int, ...]] = []
    last: NDArray[np.uint8] | None = None
    seq = 0
    end = time.monotonic() + CAMERA_SAMPLE_S
    while time.monotonic() < end:
        frame = source.wait_for(seq, max(0.05, end - time.monotonic()))
        if frame is None:
            continue
        seq = frame.seq
        times.append(frame.t_capture_s)
        shapes.append(frame.image.shape)
        last = frame.image
    return times, shapes, last


def _rendered_frame(cfg: MasConfig) -> NDArray[np.uint8]:
    from mas.calibrate.synthetic import floor_frame

    cam = cfg.camera
    try:
        head = cfg.sensor_head.head_for(cam.width_px, cam.height_px)
    except ValueError:
        head = cfg.sensor_head.head()
    return floor_frame(head, np.random.default_rng(0))


def measure_cycle(
    cfg: MasConfig, frame: NDArray[np.uint8], cycles: int = 40
) -> tuple[float, float]:
    """(p50, p99) in ms of MasCore.sense on ``frame``: the work between capture and packet."""
    from mas.core import MasCore, SensorInputs

    core = MasCore(cfg, os.urandom(32))
    now = 0.0
    times = []
    for k in range(cycles + 5):
        now += cfg.link.cycle_period_s
        inputs = SensorInputs(image=frame, frame_t_s=now, attitude=(0.0, 0.0))
        t0 = time.perf_counter()
        core.sense(now, inputs)
        if k >= 5:  # the first cycles allocate buffers
            times.append((time.perf_counter() - t0) * 1e3)
    arr = np.array(times)
    return float(np.percentile(arr, 50)), float(np.percentile(arr, 99))


async def query_firmware(port: str, baud: int) -> tuple[str | None, bool]:
    """Send ``?FID`` once; (the firmware string or None, whether the controller echoed)."""
    import serial_asyncio_fast

    from mas.motors import codec

    reader, writer = await serial_asyncio_fast.open_serial_connection(
        url=port, baudrate=baud, bytesize=8, parity="N", stopbits=1
    )
    parser = codec.ReplyParser()
    echo = False
    try:
        writer.write(codec.QUERY_FIRMWARE)
        await writer.drain()
        loop = asyncio.get_running_loop()
        end = loop.time() + SERIAL_REPLY_TIMEOUT_S
        while (left := end - loop.time()) > 0:
            try:
                data = await asyncio.wait_for(reader.read(256), left)
            except TimeoutError:
                break
            if not data:
                break
            for reply in parser.feed(data):
                if reply.kind is codec.ReplyKind.ECHO:
                    echo = True
                elif reply.kind is codec.ReplyKind.ANSWER and reply.name == "FID":
                    return reply.value, echo
        return None, echo
    finally:
        writer.close()
        with contextlib.suppress(Exception):
            await asyncio.wait_for(writer.wait_closed(), 1.0)


__all__: Sequence[str] = ["MasDevices", "measure_cycle", "query_firmware"]
