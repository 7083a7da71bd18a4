"""Fixtures for the MAS daemon tests: a link key, small scenarios, an in-process daemon."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator
from dataclasses import replace
from pathlib import Path
from typing import Any

import pytest

from mas.config import MasConfig
from mas.daemon.daemon import DaemonOptions, MasDaemon
from mas.daemon.probe import ScriptedStation
from protocol.keys import generate_key_file, load_key
from sim.scenario import load_scenario

FLAT = """
name = "{name}"
duration_s = 30.0
seed = 5

[terrain]
size_m = [40.0, 8.0]
resolution_m = 0.02
origin_m = [-2.0, -4.0]
"""


def write_scenario(directory: Path, name: str = "flat", faults: str = "") -> Path:
    """A flat 40 m strip (room to drive at 0.86 m/s), with optional [[fault]] tables."""
    p = directory / f"{name}.toml"
    p.write_text(FLAT.format(name=name) + faults)
    return p


@pytest.fixture
def key_file(tmp_path: Path) -> Path:
    return generate_key_file(tmp_path / "link.key")


@pytest.fixture
def flat_scenario(tmp_path: Path) -> Path:
    return write_scenario(tmp_path)


@contextlib.asynccontextmanager
async def running_daemon(
    scenario: Path,
    key: Path,
    *,
    report: Path | None = None,
    record: Path | None = None,
    **watchdog: Any,
) -> AsyncIterator[MasDaemon]:
    """An in-process ``mas run --sim`` on 127.0.0.1:0, stopped (motors first) on exit."""
    cfg = MasConfig()
    cfg = replace(
        cfg,
        link=replace(cfg.link, listen="127.0.0.1:0"),
        watchdog=replace(cfg.watchdog, **watchdog),
    )
    opts = DaemonOptions(
        report=str(report) if report else None,
        record=str(record) if record else None,
        ready_line=False,
    )
    daemon = MasDaemon(cfg, load_key(key), opts, scenario=load_scenario(scenario))
    task = asyncio.create_task(daemon.run())
    ready = asyncio.create_task(daemon.ready.wait())
    await asyncio.wait({task, ready}, timeout=20, return_when=asyncio.FIRST_COMPLETED)
    if task.done():
        ready.cancel()
        task.result()  # raise the start-up error
    assert daemon.ready.is_set(), "daemon not ready within 20 s"
    try:
        yield daemon
    finally:
        daemon.request_stop("interrupted")
        await asyncio.wait_for(task, 20)


@contextlib.asynccontextmanager
async def connected_station(daemon: MasDaemon, key: Path) -> AsyncIterator[ScriptedStation]:
    """A scripted operator station with its link established to ``daemon``, closed on exit."""
    assert daemon.listening is not None
    st = ScriptedStation(load_key(key), daemon.listening)
    await st.start()
    try:
        await st.wait_for(lambda: st.established, 5, "handshake")
        yield st
    finally:
        await st.close()
