"""RcsRun over real UDP on 127.0.0.1 against the in-process fake MAS (real link, real gate).

Bounds are generous (several T_s plus slack): the machine is shared, and these tests check
behaviour, not timing.
"""

import asyncio
import math
from collections.abc import Callable

from common.recorder import Recorder, read_records
from protocol.messages import FaultFlag
from rcs.config import RcsConfig
from rcs.daemon.app import RcsRun
from rcs.daemon.cycle_record import CHANNEL, META_CHANNEL
from rcs.daemon.haptics_out import HapticsOut
from rcs.daemon.operator import JoystickInput, KeyboardInput, ScriptedInput
from rcs.daemon.options import keyboard_for
from rcs.haptics.ffeffect import Effect
from rcs.input.config import JoystickConfig
from rcs.input.evdev_device import JoystickSession
from rcs.input.joystick import Joystick
from rcs.input.script import OperatorStep
from rcs.supervisor import StopKind
from tests.daemon_rcs.fake_mas import FakeMas
from tests.daemon_rcs.helpers import PSK
from tests.input.fake_evdev import ABS_Y, BTN_TRIGGER, FF_SPRING, FakeDevice

CFG = RcsConfig()
DRIVE = [OperatorStep(0.0, 0.5, 0.0)]


async def until(cond: Callable[[], bool], timeout_s: float = 5.0) -> bool:
    loop = asyncio.get_running_loop()
    end = loop.time() + timeout_s
    while loop.time() < end:
        if cond():
            return True
        await asyncio.sleep(0.02)
    return cond()


async def start(run: RcsRun, stop: asyncio.Event, **kw: object) -> asyncio.Task[object]:
    task: asyncio.Task[object] = asyncio.ensure_future(run.run(stop, **kw))  # type: ignore[arg-type]
    return task


async def test_scripted_operator_drives_the_robot_and_records(tmp_path):
    """Armed from the start, the script drives the fake robot; every cycle is recorded; the run
    ends at its duration with a zero command, and the accounting covers the run."""
    mas = FakeMas(PSK)
    addr = await mas.start()
    rec = Recorder(tmp_path / "rcs.mcap")
    run = RcsRun(
        CFG,
        PSK,
        addr,
        operator=ScriptedInput(DRIVE),
        start_armed=True,
        recorder=rec,
        record_meta={"scenario": "flat"},
    )
    stop = asyncio.Event()
    result = await run.run(stop, duration_s=1.5, connect_timeout_s=5.0)
    await asyncio.sleep(0.1)
    try:
        assert result.end_reason == "duration" and result.started
        assert mas.state.distance_m > 0.2
        assert mas.gate.accepted > 10 and mas.state.out_of_order_applied == 0
        assert mas.state.v_mps < 0.5  # the closing zero command has started the stop
        assert 1.4 <= result.duration_s <= 2.5
        assert result.stopped_s < 0.5 and result.restricted_s == 0.0
        assert result.link["rtt_ms_p50"] is not None
        cycles = [m for _, _, m in read_records(tmp_path / "rcs.mcap", channel=CHANNEL)]
        assert len(cycles) >= 10 and all(m["decision"] is not None for m in cycles)
        (meta,) = [m for _, _, m in read_records(tmp_path / "rcs.mcap", channel=META_CHANNEL)]
        assert meta["scenario"] == "flat" and meta["supervisor"] == "full"
    finally:
        mas.close()


async def test_mas_gone_alarms_and_a_restarted_mas_does_not_move():
    """Killing the MAS: link-loss alarm and stop; a new MAS on the same port connects, but the
    scripted operator (still pushing) never re-enables it, so the robot stays stopped."""
    mas = FakeMas(PSK)
    addr = await mas.start()
    run = RcsRun(CFG, PSK, addr, operator=ScriptedInput(DRIVE), start_armed=True)
    stop = asyncio.Event()
    task = await start(run, stop)
    try:
        assert await until(lambda: mas.state.distance_m > 0.1)
        mas.close()  # the robot's daemon is gone
        assert await until(lambda: any(a.key == "link_lost" for a in run.alarms), 3.0)
        assert await until(lambda: getattr(run.core.decision, "stop", None) is StopKind.LINK)
        assert not run.core.armed
        mas2 = FakeMas(PSK)
        await mas2.start(addr)
        try:
            assert await until(lambda: run.core.link_ok and run.core.latest is not None, 6.0)
            await asyncio.sleep(1.0)  # the operator keeps pushing for a while
            assert mas2.state.distance_m == 0.0 and mas2.gate.latch is not None
            assert any(a.key == "not_enabled" for a in run.alarms)
            assert run.core.stats.link_losses == 1
        finally:
            mas2.close()
    finally:
        stop.set()
        await task


async def test_keyboard_space_re_enables_after_a_watchdog_stop():
    """A robot latched by its watchdog moves again only after the operator's neutral (space)."""
    mas = FakeMas(PSK)
    addr = await mas.start()
    kb = KeyboardInput(keyboard_for(CFG))
    run = RcsRun(CFG, PSK, addr, operator=kb)
    stop = asyncio.Event()
    task = await start(run, stop)
    try:
        assert await until(lambda: run.core.link_ok and mas.gate.latch is None)  # armed at zero
        for _ in range(3):
            kb.feed(b"\x1b[A", 0.0)  # up: 30 % forward
        assert await until(lambda: mas.state.distance_m > 0.05)
        mas.gate.link_lost(0.0)  # the robot latches a stop on its own
        assert await until(lambda: not run.core.armed)  # seen in telemetry: disarmed
        moved = mas.state.distance_m
        await asyncio.sleep(0.5)
        assert mas.state.distance_m - moved < 0.05  # still pushing: no re-enable
        kb.feed(b" ", 0.0)  # space: neutral -> armed -> REENABLE
        assert await until(lambda: mas.gate.latch is None)
        kb.feed(b"w", 0.0)
        assert await until(lambda: mas.state.v_mps > 0.02)
    finally:
        stop.set()
        await task
        mas.close()


def joystick_input(pool: list[FakeDevice]) -> JoystickInput:
    """A joystick session whose opener hands out the fakes in ``pool`` (append one to replug)."""
    jcfg = JoystickConfig(device="/dev/input/fake", reconnect_s=0.05)

    def opener(path: str) -> FakeDevice:
        from common.cli import UsageError

        if not pool:
            raise UsageError(f"no such input device {path}")
        return pool.pop(0)

    p = CFG.vehicle
    j = Joystick(jcfg, p.v_max_mps, p.v_rev_max_mps, p.omega_max_rad_s)
    session = JoystickSession(j, jcfg, CFG.haptics, opener=opener)
    session.connect()
    return JoystickInput(session)


def conditions(data: bytes) -> list[tuple[int, int, int, int]]:
    """(centre, deadband, right_coeff, left_coeff) of the two axes of a packed FF_SPRING."""
    e = Effect.from_buffer_copy(data)
    return [(c.center, c.deadband, c.right_coeff, c.left_coeff) for c in e.u.condition]


async def test_joystick_link_loss_cue_unplug_and_rearming():
    """With the joystick: the link-loss cue is a centring spring; an unplug stops and alarms;
    after the replug nothing moves until stick neutral and a fresh deadman press."""
    first, second = FakeDevice(), FakeDevice()
    pool = [first]
    op = joystick_input(pool)
    haptics = HapticsOut(op.session)
    mas = FakeMas(PSK)
    addr = await mas.start()
    run = RcsRun(CFG, PSK, addr, operator=op, haptics=haptics)
    stop = asyncio.Event()
    task = await start(run, stop)
    try:
        await until(lambda: run.core.link_ok)
        first.press(BTN_TRIGGER)  # deadman at neutral: armed
        assert await until(lambda: mas.gate.latch is None)
        first.move(ABS_Y, 200)  # pushed forward
        assert await until(lambda: mas.state.v_mps > 0.05)
        (normal,) = first.effects.values()
        assert normal[0] == FF_SPRING
        assert conditions(normal)[1][1] > 0  # the v wall has its deadband (Table 4: 10^2)
        # unplug: stop and alarm
        first.unplug()
        assert await until(lambda: any(a.key == "joystick_lost" for a in run.alarms))
        assert await until(lambda: mas.state.v_mps == 0.0)
        # replug (the second device), stick still pushed and deadman held: nothing moves
        second.axes[ABS_Y] = second.axes[ABS_Y]._replace(value=200)
        second.held.add(BTN_TRIGGER)
        pool.append(second)
        assert await until(lambda: op.session.device is second, 3.0)
        await asyncio.sleep(0.4)
        assert mas.state.v_mps == 0.0
        assert not any(a.key == "joystick_lost" for a in run.alarms)
        second.move(ABS_Y, 512)  # neutral, then a fresh deadman press
        second.press(BTN_TRIGGER, False)
        second.press(BTN_TRIGGER)
        second.move(ABS_Y, 200)
        assert await until(lambda: mas.state.v_mps > 0.05)
        # link loss: the cue (centring, no deadband) replaces the supervisor's springs
        mas.close()
        assert await until(lambda: haptics.cue_active, 3.0)
        assert haptics.cues == 1
        (eid,) = second.effects
        x, y = conditions(second.effects[eid])
        assert x[:2] == y[:2] == (0, 0)  # centred, no deadband
        assert min(x[2], x[3], y[2], y[3]) > 30000  # full coefficient on both sides
    finally:
        stop.set()
        await task
        mas.close()
    assert first.closed and second.closed


async def test_connect_timeout_when_nothing_answers():
    """With no MAS at the address the run gives up after the connect timeout, with an alarm."""
    import socket

    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    addr = s.getsockname()
    try:
        run = RcsRun(CFG, PSK, addr, operator=ScriptedInput(DRIVE), start_armed=True)
        stop = asyncio.Event()
        result = await run.run(stop, connect_timeout_s=0.6, duration_s=5.0)
        assert result.end_reason == "connect_timeout" and not result.started
    finally:
        s.close()


async def test_envelope_interventions_are_counted_from_telemetry():
    """Packets flagged ENVELOPE_ACTIVE are shown as interventions (episodes and packets)."""
    mas = FakeMas(PSK)
    addr = await mas.start()
    run = RcsRun(CFG, PSK, addr, operator=ScriptedInput(DRIVE), start_armed=True)
    stop = asyncio.Event()
    task = await start(run, stop)
    try:
        assert await until(lambda: run.core.link_ok and run.core.latest is not None)
        mas.state.envelope_reason = 4
        assert await until(lambda: run.status.envelope.packets >= 3)
        mas.state.envelope_reason = 0
        assert await until(lambda: not run.status.envelope.active)
        assert run.status.envelope.episodes == 1 and run.status.envelope.reason == 4
        rx = run.core.latest
        assert rx is not None and not rx.telemetry.faults & FaultFlag.ENVELOPE_ACTIVE
        assert math.isfinite(run.status.envelope.v_mps)
    finally:
        stop.set()
        await task
        mas.close()
