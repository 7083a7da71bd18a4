"""Inclinometer readings for calibration: taken live through the real driver, or saved to and
loaded from JSON-lines files (one object per sample, device-frame angles as reported)::

    {"t_s": 12.345, "roll_dev_rad": 0.0123, "pitch_dev_rad": -0.0045, "yaw_dev_rad": 1.57}
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import math
from dataclasses import replace
from pathlib import Path

from common.cli import UsageError
from common.files import atomic_write_text
from mas.inclinometer.attitude import DeviceAttitude
from mas.inclinometer.config import InclinometerConfig
from mas.inclinometer.driver import InclinometerDriver, InclinometerReading

CONNECT_TIMEOUT_S = 3.0

Sample = tuple[float, DeviceAttitude]  # (time stamp, device angles)


async def read_samples(
    cfg: InclinometerConfig, seconds: float, *, connect_timeout_s: float = CONNECT_TIMEOUT_S
) -> list[Sample]:
    """Every reading the driver delivers for ``seconds`` after its first one.

    Raises UsageError (naming the port and the fix) when no reading arrives in time."""
    got: list[Sample] = []
    first = asyncio.Event()

    def on_reading(r: InclinometerReading) -> None:
        got.append((r.t_s, r.device))
        first.set()

    driver = InclinometerDriver(cfg, on_reading=on_reading)
    task = asyncio.create_task(driver.run(), name="calibrate-inclinometer")
    try:
        try:
            await asyncio.wait_for(first.wait(), connect_timeout_s)
        except TimeoutError:
            why = driver.stats.last_error or (
                f"inclinometer on {cfg.port} sent no valid reading within {connect_timeout_s:g} s: "
                f"check [inclinometer] protocol ({cfg.protocol}), mode and baud ({cfg.baud})"
            )
            raise UsageError(why) from None
        got.clear()  # start the window at the first reading
        await asyncio.sleep(seconds)
        return list(got)
    finally:
        await driver.stop()
        with contextlib.suppress(Exception):
            await asyncio.wait_for(task, 2.0)
        if not task.done():
            task.cancel()


def port_config(cfg: InclinometerConfig, port: str | None) -> InclinometerConfig:
    """The configured inclinometer (serial), optionally on another port."""
    out = cfg if port is None else replace(cfg, port=port)
    return replace(out, backend="serial")


def save_samples(path: Path, samples: list[Sample]) -> None:
    lines = [
        json.dumps(
            {
                "t_s": t,
                "roll_dev_rad": a.roll_rad,
                "pitch_dev_rad": a.pitch_rad,
                "yaw_dev_rad": a.yaw_rad,
            }
        )
        for t, a in samples
    ]
    atomic_write_text(path, "\n".join(lines) + "\n")


def load_samples(path: Path) -> list[Sample]:
    """Samples from a JSON-lines file written by :func:`save_samples`."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise UsageError(f"{path}: cannot read ({e.strerror}); check the path") from None
    out: list[Sample] = []
    for n, line in enumerate(text.splitlines(), 1):
        if not line.strip():
            continue
        try:
            obj = json.loads(line)
            t = float(obj["t_s"])
            a = DeviceAttitude(
                float(obj["roll_dev_rad"]), float(obj["pitch_dev_rad"]), float(obj["yaw_dev_rad"])
            )
        except (ValueError, KeyError, TypeError):
            raise UsageError(
                f"{path}:{n}: expected a JSON object with t_s, roll_dev_rad, pitch_dev_rad and "
                "yaw_dev_rad (as written by `mas calibrate level --save-dir`)"
            ) from None
        if not all(math.isfinite(v) for v in (t, a.roll_rad, a.pitch_rad, a.yaw_rad)):
            raise UsageError(f"{path}:{n}: non-finite value")
        out.append((t, a))
    return out
