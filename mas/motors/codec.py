"""RoboteQ serial protocol: command encoding and a tolerant reply parser (sans-IO).

Facts from RoboteQ's "Advanced Digital Motor Controller User Manual" (v1.8 2017, v2.0 2019,
v2.1 2020), checked for this module:

- Commands are ASCII and end in ``\\r`` (``_`` is also accepted by the controller). Realtime
  commands start with ``!``, queries with ``?``, configuration writes with ``^`` and reads
  with ``~``.
- ``!S cc nn``: motor speed; in closed-loop speed mode ``nn`` is in RPM. ``!G cc nn``: motor
  command, -1000..1000 of full power (open loop). ``!EX`` emergency stop, ``!MG`` release.
- ``?S`` (no channel) answers ``S=a:b``, one field per channel, in RPM from the encoders.
  ``?FID`` answers ``FID=<firmware string>``; ``?FF`` answers ``FF=<bits>``.
- ``^RWD nn``: serial watchdog in ms (0 disables, 0..65000, default 1000). Only realtime
  (``!``) commands refresh it; queries and configuration traffic do not.
- ``^MAC cc nn`` / ``^MDEC cc nn``: acceleration / deceleration in 0.1 RPM/s (0..500000,
  default 10000 = 1000 RPM/s; 0 bypasses the ramp). Without an encoder the value is relative
  to the Max RPM configuration (MXRPM).
- The controller echoes every valid character it receives (``^ECHOF 1`` turns that off; 0 turns
  it back on). A command without a reply is acknowledged with ``+\\r``; a query's answer is its
  acknowledgement; a rejected command or query gives ``-\\r``.
"""

from __future__ import annotations

import enum
import math
import re
from dataclasses import dataclass

TERMINATOR = b"\r"

QUERY_SPEEDS = b"?S\r"
QUERY_FIRMWARE = b"?FID\r"
QUERY_FAULTS = b"?FF\r"
EMERGENCY_STOP = b"!EX\r"
RELEASE_EMERGENCY_STOP = b"!MG\r"
ECHO_OFF = b"^ECHOF 1\r"
ECHO_ON = b"^ECHOF 0\r"

POWER_LIMIT = 1000  # !G range is -1000..1000
SPEED_LIMIT = 65535  # !S range in RPM
WATCHDOG_MAX_MS = 65000
RAMP_MAX = 500000  # MAC/MDEC range, 0.1 RPM/s
MAX_LINE = 256  # longest reply we accept before treating the line as garbage

_ECHO_PREFIXES = frozenset(b"!?^~%#")
_ANSWER = re.compile(r"^([A-Z][A-Z0-9]*)=(.*)$")


class FaultFlags(enum.IntFlag):
    """``?FF`` bits (manual: f1 .. f8)."""

    NONE = 0
    OVERHEAT = 1
    OVERVOLTAGE = 2
    UNDERVOLTAGE = 4
    SHORT_CIRCUIT = 8
    EMERGENCY_STOP = 16
    SENSOR_FAULT = 32
    MOSFET_FAILURE = 64
    DEFAULT_CONFIG_LOADED = 128


def _channel(channel: int) -> int:
    if isinstance(channel, bool) or not isinstance(channel, int) or not 1 <= channel <= 8:
        raise ValueError(f"motor channel must be an integer 1..8, got {channel!r}")
    return channel


def _integer(value: float, name: str, lo: int, hi: int) -> int:
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value!r}")
    n = round(value)
    if not lo <= n <= hi:
        raise ValueError(f"{name} must lie in {lo}..{hi}, got {value!r}")
    return int(n)


def speed_command(channel: int, rpm: float) -> bytes:
    """``!S cc nn``: closed-loop speed in RPM (rounded to a whole RPM)."""
    n = _integer(rpm, "speed", -SPEED_LIMIT, SPEED_LIMIT)
    return f"!S {_channel(channel)} {n}\r".encode("ascii")


def power_command(channel: int, level: float) -> bytes:
    """``!G cc nn``: open-loop command, -1000..1000 of full power."""
    n = _integer(level, "power level", -POWER_LIMIT, POWER_LIMIT)
    return f"!G {_channel(channel)} {n}\r".encode("ascii")


def query(name: str, channel: int | None = None) -> bytes:
    """``?NAME`` or ``?NAME cc``."""
    if not re.fullmatch(r"[A-Z][A-Z0-9]*", name):
        raise ValueError(f"query name must be upper-case letters and digits, got {name!r}")
    tail = "" if channel is None else f" {_channel(channel)}"
    return f"?{name}{tail}\r".encode("ascii")


def watchdog_config(timeout_ms: int) -> bytes:
    """``^RWD nn``: the controller stops the motors after ``nn`` ms without a ``!`` command."""
    return f"^RWD {_integer(timeout_ms, 'watchdog', 0, WATCHDOG_MAX_MS)}\r".encode("ascii")


def acceleration_config(channel: int, tenths_rpm_s: int) -> bytes:
    """``^MAC cc nn``: acceleration in 0.1 RPM/s."""
    n = _integer(tenths_rpm_s, "acceleration", 0, RAMP_MAX)
    return f"^MAC {_channel(channel)} {n}\r".encode("ascii")


def deceleration_config(channel: int, tenths_rpm_s: int) -> bytes:
    """``^MDEC cc nn``: deceleration in 0.1 RPM/s."""
    n = _integer(tenths_rpm_s, "deceleration", 0, RAMP_MAX)
    return f"^MDEC {_channel(channel)} {n}\r".encode("ascii")


def ramp_tenths(rpm_per_s: float) -> int:
    """RPM/s -> the controller's 0.1 RPM/s units, at least 1 (0 would bypass the ramp)."""
    if not math.isfinite(rpm_per_s) or rpm_per_s <= 0:
        raise ValueError(f"ramp rate must be a positive finite RPM/s, got {rpm_per_s!r}")
    return max(1, min(RAMP_MAX, round(rpm_per_s * 10)))


class ReplyKind(enum.Enum):
    ECHO = "echo"  # our own command coming back
    ACK = "ack"  # "+"
    NAK = "nak"  # "-"
    ANSWER = "answer"  # "NAME=value"
    GARBAGE = "garbage"  # anything else (line noise, a corrupted reply)


@dataclass(frozen=True)
class Reply:
    kind: ReplyKind
    text: str
    name: str = ""
    value: str = ""

    def int_fields(self) -> tuple[int, ...]:
        """The colon-separated integers of an answer (``S=12:-7`` -> (12, -7))."""
        if self.kind is not ReplyKind.ANSWER:
            raise ValueError(f"not an answer: {self.text!r}")
        try:
            return tuple(int(part) for part in self.value.split(":"))
        except ValueError:
            raise ValueError(f"malformed {self.name} answer: {self.text!r}") from None


def classify(line: str) -> Reply:
    """One complete line (without its terminator) -> a Reply."""
    text = line.strip()
    if text == "+":
        return Reply(ReplyKind.ACK, text)
    if text == "-":
        return Reply(ReplyKind.NAK, text)
    if text and ord(text[0]) in _ECHO_PREFIXES:
        return Reply(ReplyKind.ECHO, text)
    m = _ANSWER.match(text)
    if m:
        return Reply(ReplyKind.ANSWER, text, m.group(1), m.group(2).strip())
    return Reply(ReplyKind.GARBAGE, text)


class ReplyParser:
    """Bytes from the controller -> Replies, whatever the read boundaries.

    Lines end at CR (a LF is treated the same, and empty lines are skipped). A byte outside
    printable ASCII cannot belong to a reply, so it discards the partial line before it: the
    parser resynchronises on the very next byte, and a reply that follows line noise directly
    is still recognised. Over-long lines are dropped as garbage.
    """

    def __init__(self, max_line: int = MAX_LINE) -> None:
        self._buf = bytearray()
        self._max_line = max_line
        self._overflow = False
        self.garbage_bytes = 0
        self.garbage_lines = 0

    def reset(self) -> None:
        self._buf.clear()
        self._overflow = False

    def feed(self, data: bytes) -> list[Reply]:
        out: list[Reply] = []
        for byte in data:
            if byte in (0x0D, 0x0A):
                self._end_line(out)
            elif 0x20 <= byte <= 0x7E:
                if self._overflow:
                    self.garbage_bytes += 1
                elif len(self._buf) >= self._max_line:
                    self._overflow = True
                    self.garbage_bytes += len(self._buf) + 1
                    self._buf.clear()
                else:
                    self._buf.append(byte)
            else:
                self.garbage_bytes += len(self._buf) + 1
                self._buf.clear()
        return out

    def _end_line(self, out: list[Reply]) -> None:
        if self._overflow:
            self._overflow = False
            self.garbage_lines += 1
            return
        if not self._buf:
            return
        reply = classify(self._buf.decode("ascii"))
        self._buf.clear()
        if reply.kind is ReplyKind.GARBAGE:
            self.garbage_lines += 1
            self.garbage_bytes += len(reply.text)
        out.append(reply)
