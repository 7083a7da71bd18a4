"""The emulated RoboteQ controller: echo, replies, ramps and its own serial watchdog (fake time)."""

import pytest

from sim.emulators.roboteq_model import RoboteqModel


def test_echo_then_ack():
    """With echo on (the default) the command comes back byte for byte, then '+\\r'."""
    m = RoboteqModel()
    assert m.receive(b"!S 1 100\r", 0.0) == b"!S 1 100\r+\r"
    assert m.commanded_rpm == (100.0, 0.0)


def test_echo_off_after_echof():
    """^ECHOF 1 is itself echoed; afterwards only replies are sent."""
    m = RoboteqModel()
    assert m.receive(b"^ECHOF 1\r", 0.0) == b"^ECHOF 1\r+\r"
    assert m.receive(b"?S\r", 0.0) == b"S=0:0\r"
    assert m.receive(b"^ECHOF 0\r", 0.0) == b"+\r"
    assert m.receive(b"?FF\r", 0.0) == b"?FF\rFF=0\r"


def test_queries_and_config_reads():
    """?FID, ?FF, ?S cc and ~ reads answer NAME=value; configuration writes take effect."""
    m = RoboteqModel(echo=False, firmware="FW 1")
    assert m.receive(b"?FID\r", 0.0) == b"FID=FW 1\r"
    assert m.receive(b"^RWD 350\r^MDEC 2 35810\r", 0.0) == b"+\r+\r"
    assert m.receive(b"~RWD\r~MDEC\r~MDEC 2\r", 0.0) == b"RWD=350\rMDEC=10000:35810\rMDEC=35810\r"
    assert m.receive(b"!S 2 -40\r?M 2\r", 0.0) == b"+\rM=-40\r"


@pytest.mark.parametrize(
    "line",
    [b"!S 3 10\r", b"!S 1\r", b"!G 1 1001\r", b"!S 1 abc\r", b"?NOPE\r", b"^RWD 70000\r", b"XYZ\r"],
)
def test_rejects_with_minus(line):
    """Unknown commands, bad channels, missing or out-of-range arguments reply '-\\r'."""
    m = RoboteqModel(echo=False)
    assert m.receive(line, 0.0) == b"-\r"
    assert m.commanded_rpm == (0.0, 0.0)


def test_split_and_underscore_terminator():
    """A command may arrive in pieces; '_' ends a command like CR (Roborun's habit)."""
    m = RoboteqModel(echo=False)
    assert m.receive(b"!S 1 ", 0.0) == b""
    assert m.receive(b"50_?S_", 0.0) == b"+\rS=0:0\r"
    assert m.commanded_rpm == (50.0, 0.0)


def test_invalid_bytes_not_echoed():
    """Non-ASCII bytes are dropped without echo, like the controller's invalid characters."""
    m = RoboteqModel()
    assert m.receive(b"!S\xff 1 5\r", 0.0) == b"!S 1 5\r+\r"


def test_ramp_at_mac_and_mdec():
    """Actual speed rises at MAC and falls at MDEC (0.1 RPM/s units)."""
    m = RoboteqModel(echo=False)
    m.receive(b"^MAC 1 20000\r^MDEC 1 10000\r!S 1 1000\r", 0.0)
    m.advance(0.0)
    m.advance(0.25)
    assert m.actual_rpm[0] == pytest.approx(500.0)  # 2000 RPM/s * 0.25 s
    m.advance(1.0)
    assert m.actual_rpm[0] == pytest.approx(1000.0)
    m.receive(b"!S 1 0\r", 1.0)
    m.advance(1.5)
    assert m.actual_rpm[0] == pytest.approx(500.0)  # 1000 RPM/s * 0.5 s


def test_watchdog_ramps_motors_to_zero_and_flags():
    """No '!' command within ^RWD: commands drop to zero, motors ramp down at MDEC, trip flagged."""
    m = RoboteqModel(echo=False)
    m.receive(b"^RWD 300\r^MDEC 1 20000\r^MDEC 2 20000\r^MAC 1 0\r^MAC 2 0\r", 0.0)
    m.receive(b"!S 1 1000\r!S 2 -1000\r", 0.0)
    m.advance(0.0)
    assert m.actual_rpm == (1000.0, -1000.0)
    for t in (0.1, 0.2, 0.29):
        m.receive(b"?S\r", t)  # queries do not refresh the watchdog
        m.advance(t)
    before = (m.watchdog_tripped, m.watchdog_trips)
    m.advance(0.30)
    assert before == (False, 0)
    assert (m.watchdog_tripped, m.watchdog_trips) == (True, 1)
    assert m.commanded_rpm == (0.0, 0.0)
    m.advance(0.55)
    assert m.actual_rpm == pytest.approx((500.0, -500.0))  # 2000 RPM/s for 0.25 s
    m.advance(1.0)
    assert m.actual_rpm == (0.0, 0.0)
    m.receive(b"!S 1 200\r", 1.0)  # the next command resumes normal operation
    assert not m.watchdog_tripped and m.commanded_rpm[0] == 200.0


def test_watchdog_disabled_and_idle():
    """^RWD 0 disables the watchdog; before any command it never trips."""
    m = RoboteqModel(echo=False)
    m.advance(100.0)
    assert not m.watchdog_tripped
    m.receive(b"^RWD 0\r!S 1 10\r", 100.0)
    m.advance(200.0)
    assert not m.watchdog_tripped and m.commanded_rpm[0] == 10.0


def test_emergency_stop_and_release():
    """!EX stops at once and sets FF bit 16; commands do nothing until !MG."""
    m = RoboteqModel(echo=False)
    m.receive(b"^MAC 1 0\r!S 1 500\r", 0.0)
    m.advance(0.0)
    m.advance(0.1)
    assert m.receive(b"!EX\r?FF\r", 0.1) == b"+\rFF=16\r"
    assert m.actual_rpm[0] == 0.0
    m.receive(b"!S 1 500\r", 0.2)
    m.advance(0.3)
    assert m.actual_rpm[0] == 0.0
    assert m.receive(b"!MG\r?FF\r", 0.3) == b"+\rFF=0\r"
    m.receive(b"!S 1 500\r", 0.3)
    m.advance(0.4)
    assert m.actual_rpm[0] == 500.0


def test_open_loop_scaled_by_mxrpm():
    """!G 500 with MXRPM 2000 commands half of 2000 RPM."""
    m = RoboteqModel(echo=False)
    m.receive(b"^MXRPM 1 2000\r!G 1 500\r", 0.0)
    assert m.commanded_rpm[0] == 1000.0


def test_silent_controller():
    """A silenced controller answers nothing and hears nothing, so its watchdog trips."""
    m = RoboteqModel(echo=False)
    m.receive(b"^RWD 100\r!S 1 100\r", 0.0)
    m.silent = True
    assert m.receive(b"!S 1 100\r", 0.05) == b""
    m.advance(0.2)
    assert m.watchdog_tripped
