"""The console: its picture of a run, its keys, and the keyboard terminal adapter on a pty."""

import asyncio
import io
import math
import os
import pty
import termios

import pytest
from rich.console import Console

from common.cli import UsageError
from protocol.messages import Envelope, FaultFlag
from rcs.config import RcsConfig
from rcs.console.app import on_keys
from rcs.console.terminal import RawTerminal
from rcs.console.view import gauge, render
from rcs.daemon.app import RcsRun
from rcs.daemon.operator import KeyboardInput, ScriptedInput
from rcs.daemon.options import keyboard_for
from rcs.input.script import OperatorStep
from tests.daemon_rcs.helpers import MAS, PSK, MemoryMas
from vehicle.prediction import TerrainPrediction, TerrainSample, TerrainStatus

SLOPE = TerrainPrediction(
    TerrainStatus.OK,
    (
        TerrainSample(0.0, 0.0, 0.0),
        TerrainSample(0.5, math.radians(20), math.radians(10)),
    ),
    unknown_distance_m=2.0,
    sensed_distance_m=2.0,
)


def text_of(run: RcsRun) -> str:
    console = Console(file=io.StringIO(), width=170, record=True, color_system=None)
    console.print(render(run))
    return console.export_text()


def driven_run(**packet: object) -> tuple[RcsRun, MemoryMas]:
    run = RcsRun(
        RcsConfig(),
        PSK,
        MAS,
        operator=ScriptedInput([OperatorStep(0.0, 0.5, 40.0)]),
        start_armed=True,
    )
    run.operator.started(0.0)
    mas = MemoryMas(run.core)
    run._after(0.0)  # the run starts when the link is up
    for _ in range(4):
        run._before(mas.t + 0.1)
        mas.packet(terrain=SLOPE, v_mps=0.3, **packet)  # type: ignore[arg-type]
        run._after(mas.t)  # as the endpoint does once the answer is sent: the bookkeeping
    run.refresh(mas.t)
    return run, mas


def test_view_shows_link_budget_command_terrain_forces_and_alarms():
    """Every row the operator needs: link, eq 1, v/omega against their bounds, the samples with
    their Table 2 case and Table 3 region, both spring axes, the envelope and the alarms."""
    run, _ = driven_run(faults=FaultFlag.CAMERA_STALE)
    text = text_of(run)
    assert "established" in text and "RTT" in text
    assert "T_s 100 ms > T_a 3.0" in text and "OK (margin" in text
    assert "v  cmd +0.50" in text and "w  cmd +40.0" in text
    assert "B1" in text and "none" in text  # roll 20, pitch 10: Table 2 none, Table 3 B1
    assert "X (omega): centre" in text and "Y (v):" in text
    assert "interventions 0" in text
    assert "camera stale on the robot" in text
    assert "mode full" in text and "scripted operator" in text


def test_view_shows_a_broken_budget_and_the_envelope_clamp():
    """A broken timing budget is shown as such; an envelope intervention with its clamp."""
    run, _ = driven_run(
        ta_ms=150.0, faults=FaultFlag.ENVELOPE_ACTIVE, envelope=Envelope(2, 0.1, 0.0)
    )
    text = text_of(run)
    assert "BROKEN" in text and "timing budget" in text
    assert "ACTIVE: reason 2" in text


def test_view_before_any_packet_and_after_link_loss():
    """Nothing received yet is said plainly; a lost link shows the remedy."""
    kb = KeyboardInput(keyboard_for(RcsConfig()))
    run = RcsRun(RcsConfig(), PSK, MAS, operator=kb)
    assert "no terrain packet yet" in text_of(run)
    mas = MemoryMas(run.core)
    run._after(0.0)
    mas.packet()
    run.core.handle_timer(mas.t + 5.0)  # nothing for 5 s: the link is lost
    run.refresh(mas.t + 5.0)
    text = text_of(run)
    assert "link lost" in text and "press space" in text
    assert "up/w faster" in text  # the keyboard's keys


def test_gauge_marks_the_allowed_interval_and_the_value():
    """The gauge shows allowed as '=', forbidden as '-', the value as '|'."""
    g = gauge(0.5, -1.0, 1.0, -1.0, 0.0, width=21).plain
    assert g.index("|") == 15 and g[:10] == "=" * 10 and g[16:] == "-" * 5


def test_keys_drive_the_keyboard_input_and_q_quits():
    """Arrow bytes go to the keyboard; q, a Ctrl-C byte or a closed terminal stop the run."""
    kb = KeyboardInput(keyboard_for(RcsConfig()))
    run = RcsRun(RcsConfig(), PSK, MAS, operator=kb)
    stop = asyncio.Event()
    on_keys(run, stop, b"\x1b[A\x1b[A", 0.0)
    assert kb.intent(0.0).v_mps > 0.1 and not stop.is_set()
    on_keys(run, stop, b"q", 0.0)
    assert stop.is_set()
    for data in (b"\x03", b""):
        s = asyncio.Event()
        on_keys(run, s, data, 0.0)
        assert s.is_set()


async def test_raw_terminal_reads_keys_and_restores_the_mode():
    """On a pty: no echo, no line buffering, signals kept; keys arrive through the loop; the
    saved mode comes back on exit and after an exception."""
    master, slave = pty.openpty()
    try:
        before = termios.tcgetattr(slave)
        got: list[bytes] = []
        loop = asyncio.get_running_loop()
        with RawTerminal(slave) as term:
            mode = termios.tcgetattr(slave)
            assert not mode[3] & termios.ICANON and not mode[3] & termios.ECHO
            assert mode[3] & termios.ISIG
            term.attach(loop, got.append)
            os.write(master, b"w\x1b[D")
            for _ in range(50):
                await asyncio.sleep(0.01)
                if got:
                    break
        assert b"".join(got) == b"w\x1b[D"
        assert termios.tcgetattr(slave) == before
        with pytest.raises(RuntimeError), RawTerminal(slave):
            raise RuntimeError("crash")
        assert termios.tcgetattr(slave) == before
    finally:
        os.close(master)
        os.close(slave)


def test_raw_terminal_needs_a_tty(tmp_path):
    """Keyboard driving without a terminal is a clear error."""
    with open(tmp_path / "f", "w+") as f, pytest.raises(UsageError, match="terminal"):
        RawTerminal(f.fileno()).__enter__()
