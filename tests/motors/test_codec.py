"""RoboteQ codec: byte-exact command encoding and a reply parser that survives echo and noise."""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from mas.motors import codec
from mas.motors.codec import FaultFlags, ReplyKind, ReplyParser

ENCODINGS = [
    (codec.speed_command(1, 120), b"!S 1 120\r"),
    (codec.speed_command(2, -85.4), b"!S 2 -85\r"),
    (codec.speed_command(1, 0.0), b"!S 1 0\r"),
    (codec.power_command(2, -1000), b"!G 2 -1000\r"),
    (codec.power_command(1, 499.6), b"!G 1 500\r"),
    (codec.query("S"), b"?S\r"),
    (codec.query("S", 2), b"?S 2\r"),
    (codec.QUERY_FIRMWARE, b"?FID\r"),
    (codec.QUERY_FAULTS, b"?FF\r"),
    (codec.EMERGENCY_STOP, b"!EX\r"),
    (codec.RELEASE_EMERGENCY_STOP, b"!MG\r"),
    (codec.watchdog_config(350), b"^RWD 350\r"),
    (codec.deceleration_config(1, 35810), b"^MDEC 1 35810\r"),
    (codec.acceleration_config(2, 10000), b"^MAC 2 10000\r"),
    (codec.ECHO_OFF, b"^ECHOF 1\r"),
]


@pytest.mark.parametrize(("encoded", "expected"), ENCODINGS)
def test_command_bytes(encoded, expected):
    """Each command encodes to the exact ASCII bytes of the RoboteQ manual, ending in CR."""
    assert encoded == expected


@pytest.mark.parametrize(
    "build",
    [
        lambda: codec.power_command(1, 1001),
        lambda: codec.speed_command(1, float("nan")),
        lambda: codec.speed_command(0, 10),
        lambda: codec.speed_command(True, 10),
        lambda: codec.watchdog_config(65001),
        lambda: codec.deceleration_config(1, -1),
        lambda: codec.acceleration_config(1, 500001),
        lambda: codec.query("s; rm"),
    ],
)
def test_out_of_range_refused(build):
    """Values outside the controller's documented ranges raise instead of sending wrong bytes."""
    with pytest.raises(ValueError):
        build()


def test_ramp_units():
    """Ramp rates convert RPM/s to the controller's 0.1 RPM/s units and never reach 0 (bypass)."""
    assert codec.ramp_tenths(1000.0) == 10000
    assert codec.ramp_tenths(0.01) == 1
    assert codec.ramp_tenths(1e9) == codec.RAMP_MAX
    with pytest.raises(ValueError):
        codec.ramp_tenths(0.0)


def kinds(replies: list[codec.Reply]) -> list[tuple[ReplyKind, str]]:
    return [(r.kind, r.text) for r in replies]


def test_echo_ack_and_answers():
    """Echoed commands, '+', '-' and NAME=value answers are told apart in one merged read."""
    p = ReplyParser()
    out = p.feed(b"!S 1 100\r+\r?S\rS=100:-42\r?XX\r-\r?FID\rFID=Roboteq v2.1 x 05/01/2024\r")
    assert kinds(out) == [
        (ReplyKind.ECHO, "!S 1 100"),
        (ReplyKind.ACK, "+"),
        (ReplyKind.ECHO, "?S"),
        (ReplyKind.ANSWER, "S=100:-42"),
        (ReplyKind.ECHO, "?XX"),
        (ReplyKind.NAK, "-"),
        (ReplyKind.ECHO, "?FID"),
        (ReplyKind.ANSWER, "FID=Roboteq v2.1 x 05/01/2024"),
    ]
    assert out[3].name == "S" and out[3].int_fields() == (100, -42)
    assert out[7].name == "FID" and out[7].value == "Roboteq v2.1 x 05/01/2024"


STREAM = b"^ECHOF 1\r+\rS=12:-7\r+\rFF=16\r-\r"


@given(st.lists(st.integers(min_value=0, max_value=len(STREAM)), max_size=8))
def test_split_reads(cuts):
    """Any split of the byte stream into reads yields the same replies as one read."""
    whole = kinds(ReplyParser().feed(STREAM))
    p = ReplyParser()
    out = []
    points = sorted(set(cuts))
    for a, b in zip([0, *points], [*points, len(STREAM)], strict=True):
        out += p.feed(STREAM[a:b])
    assert kinds(out) == whole


def test_crlf_and_blank_lines():
    """CR LF endings and blank lines do not create spurious replies."""
    out = ReplyParser().feed(b"\r\n+\r\n\r\nS=1:2\r\n")
    assert kinds(out) == [(ReplyKind.ACK, "+"), (ReplyKind.ANSWER, "S=1:2")]


def test_binary_noise_resyncs_on_next_byte():
    """Non-ASCII noise discards only the partial line before it: a reply right after survives."""
    p = ReplyParser()
    out = p.feed(b"S=1\xff\x00\x9b+\r")
    assert kinds(out) == [(ReplyKind.ACK, "+")]
    assert p.garbage_bytes == 6


def test_printable_garbage_is_a_garbage_line():
    """A printable line that is no echo, ack or answer is reported as garbage and counted."""
    p = ReplyParser()
    out = p.feed(b"hello world\r+\r")
    assert kinds(out) == [(ReplyKind.GARBAGE, "hello world"), (ReplyKind.ACK, "+")]
    assert p.garbage_lines == 1


def test_overlong_line_dropped():
    """A line longer than MAX_LINE is dropped whole; the parser continues with the next line."""
    p = ReplyParser()
    out = p.feed(b"A" * (codec.MAX_LINE + 50) + b"\r+\r")
    assert kinds(out) == [(ReplyKind.ACK, "+")]
    assert p.garbage_lines == 1


def test_malformed_answer_fields():
    """Non-numeric answer fields raise ValueError rather than returning a wrong speed."""
    (reply,) = ReplyParser().feed(b"S=12:x\r")
    with pytest.raises(ValueError):
        reply.int_fields()


def test_fault_flag_bits():
    """?FF bits map to the manual's f1..f8 (16 = emergency stop)."""
    flags = FaultFlags(16 | 1)
    assert FaultFlags.EMERGENCY_STOP in flags and FaultFlags.OVERHEAT in flags
    assert FaultFlags.OVERVOLTAGE not in flags
