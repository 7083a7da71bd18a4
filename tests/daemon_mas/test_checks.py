"""The daemon's pure checks: the timing budget (eq 1) and the local-fault latch ownership."""

from mas.command_gate import GateCommand, Latch
from mas.config import MasConfig
from mas.core import MasCore, SensorInputs
from mas.daemon.budget import TimingBudget
from mas.daemon.faults import LocalFaults
from protocol.messages import FaultFlag

PSK = bytes(range(32))


def latch(core: MasCore) -> Latch | None:
    """The gate's latch (a call, so the type checker does not pin it after an assert)."""
    return core.gate.latch


def active(b: TimingBudget) -> bool:
    return b.active


def enabled_core() -> MasCore:
    core = MasCore(MasConfig(), PSK)
    assert core.gate.offer(GateCommand(0.0, 0.0, reenable=True), 1, 0.0)
    assert core.gate.offer(GateCommand(0.5, 0.0), 2, 0.0)
    assert latch(core) is None
    return core


def test_budget_alarms_on_repeated_breaks_only() -> None:
    """One late cycle is noise; three in a window raise one episode; a clean window clears it."""
    b = TimingBudget(0.1, window_cycles=10, alarm_cycles=3)
    assert not b.update(0.15, 0.001)  # one break
    for _ in range(10):  # the break leaves the window
        assert not b.update(0.01, 0.001)
    assert not b.active
    raised = [b.update(0.09, 0.02) for _ in range(3)]  # T_a + RTT = 0.11 >= T_s
    assert raised == [False, False, True] and active(b) and b.episodes == 1
    assert b.last_margin_s is not None and b.last_margin_s < 0
    assert not b.update(0.2, None)  # still the same episode
    for _ in range(10):
        b.update(0.01, 0.001)
    assert not active(b) and b.episodes == 1 and b.broken_cycles == 5


def test_a_lost_sensor_stops_and_recovers_to_not_enabled() -> None:
    """A cause latches FAULT; once gone for recover_s the robot waits for a re-enable."""
    core = enabled_core()
    f = LocalFaults(core, recover_s=1.0)
    f.raise_("camera", "camera: stalled for 1.2 s", 10.0)
    assert latch(core) is Latch.FAULT
    assert core.gate.output(10.0).stopping
    f.raise_("camera", "camera: stalled for 1.3 s", 10.1)  # lasting: still one event
    assert f.count == 1
    f.clear("camera", 10.5)
    f.update(11.0)
    assert latch(core) is Latch.FAULT  # not yet recover_s
    f.update(11.6)
    assert latch(core) is Latch.NOT_ENABLED
    assert not core.gate.offer(GateCommand(0.5, 0.0), 3, 11.7)  # no restart by itself
    assert core.gate.offer(GateCommand(0.0, 0.0, reenable=True), 4, 11.8)


def test_someone_elses_fault_is_never_cleared() -> None:
    """A FAULT the envelope latched (another reason) stays, whatever the daemon's causes do."""
    core = enabled_core()
    f = LocalFaults(core, recover_s=0.0)
    core.local_fault("envelope: roll past the static limit", 1.0)
    f.raise_("inclinometer", "inclinometer: unplugged for 1.1 s", 1.1)
    f.clear("inclinometer", 1.2)
    f.update(5.0)
    assert latch(core) is Latch.FAULT
    # and the other way round: a fault latched after the daemon's is not the daemon's to clear
    core2 = enabled_core()
    g = LocalFaults(core2, recover_s=0.0)
    g.raise_("camera", "camera: stalled for 1.0 s", 1.0)
    core2.local_fault("envelope: pitch rate shows tip onset", 1.05)
    g.clear("camera", 1.1)
    g.update(2.0)
    assert latch(core2) is Latch.FAULT


def test_loop_stall_flag_lasts_while_its_latch_is_held() -> None:
    """LOOP_STALL is flagged from the stall until the latch drops to not-enabled; a motor
    fault never recovers by itself."""
    core = enabled_core()
    f = LocalFaults(core, recover_s=0.5)
    f.raise_("loop", "loop stall: event loop blocked 400 ms", 1.0)
    f.clear("loop", 1.0)
    assert f.flags() & FaultFlag.LOOP_STALL
    f.update(1.6)
    assert latch(core) is Latch.NOT_ENABLED and not f.flags()
    f.raise_("motor", "motor: serial port closed", 2.0)
    f.clear("motor", 2.1)
    f.update(100.0)
    assert latch(core) is Latch.FAULT


def test_a_local_fault_shows_as_a_latched_stop_in_telemetry() -> None:
    """The packet carries the latched stop (the RCS re-arms) and the daemon's own flags."""
    core = enabled_core()
    core.local_fault("loop stall", 1.0)
    core.extra_faults = FaultFlag.LOOP_STALL | FaultFlag.TIMING_BUDGET
    core.sense(1.0, SensorInputs())
    core.publish(1.01)
    tm = core.last_telemetry
    assert tm is not None
    assert tm.faults & FaultFlag.WATCHDOG_STOP_LATCHED
    assert tm.faults & FaultFlag.LOOP_STALL and tm.faults & FaultFlag.TIMING_BUDGET
