"""The MAS command gate: enable from neutral, newest-only, watchdog latch, e-stop, faults."""

from mas.command_gate import CommandGate, GateCommand, Latch

GO = GateCommand(0.5, 0.1, reenable=False)
ARM = GateCommand(0.0, 0.0, reenable=True)


def test_nothing_moves_before_enable():
    """At boot a driving command is refused until a neutral re-enable arrives."""
    g = CommandGate(0.25)
    assert not g.offer(GO, 1, 0.0)
    assert g.output(0.0).v_mps == 0.0 and g.latch is Latch.NOT_ENABLED
    assert g.offer(ARM, 2, 0.05)
    assert g.offer(GO, 3, 0.1)
    assert g.output(0.1).v_mps == 0.5 and g.latch is None


def test_reenable_needs_neutral_command():
    """A re-enable flag on a moving command does not clear the latch."""
    g = CommandGate(0.25)
    assert not g.offer(GateCommand(0.3, 0.0, reenable=True), 1, 0.0)
    assert g.latch is Latch.NOT_ENABLED


def test_only_newest_applies():
    """A command whose sequence is not above the last applied one is ignored."""
    g = CommandGate(0.25)
    g.offer(ARM, 5, 0.0)
    g.offer(GO, 7, 0.01)
    assert not g.offer(GateCommand(0.9, 0.0), 6, 0.02)
    assert g.output(0.02).v_mps == 0.5 and g.rejected_out_of_order == 1


def test_watchdog_latches_until_reenabled():
    """No command for longer than the timeout stops and latches; commands alone do not restart."""
    g = CommandGate(0.25)
    g.offer(ARM, 1, 0.0)
    g.offer(GO, 2, 0.0)
    assert g.output(0.2).v_mps == 0.5
    out = g.output(0.26)
    assert out.stopping and out.latch is Latch.WATCHDOG and g.watchdog_trips == 1
    assert not g.offer(GO, 3, 0.3)  # the link is back, the stick still pushed: stays stopped
    assert g.output(0.3).v_mps == 0.0
    assert g.offer(ARM, 4, 0.4) and g.offer(GO, 5, 0.45)
    assert g.output(0.45).v_mps == 0.5


def test_estop_and_fault_latch():
    """An e-stop latches; a local fault latches and needs clearing and a re-enable."""
    g = CommandGate(0.25)
    g.offer(ARM, 1, 0.0)
    g.offer(GateCommand(0.5, 0.0, estop=True), 2, 0.01)
    assert g.latch is Latch.ESTOP and g.output(0.01).v_mps == 0.0
    f = CommandGate(0.25)
    f.offer(ARM, 1, 0.0)
    f.fault("imu unplugged", 0.03)
    assert not f.offer(ARM, 2, 0.04) and f.latch is Latch.FAULT
    f.clear_fault()
    assert f.offer(ARM, 3, 0.05)
    assert f.output(0.05).latch is None


def test_non_finite_command_refused():
    """A NaN command is refused and changes nothing."""
    g = CommandGate(0.25)
    g.offer(ARM, 1, 0.0)
    g.offer(GO, 2, 0.0)
    assert not g.offer(GateCommand(float("nan"), 0.0), 3, 0.01)
    assert g.output(0.01).v_mps == 0.5 and g.rejected_bad == 1
