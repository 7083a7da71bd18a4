"""MicroStrain 3DM-GX1 serial protocol (sans-IO): commands, the 0x0E reply, and a resynchronising
byte-stream parser.

Facts (DESIGN.md §4, checked against public drivers of the device):
- 38400 8N1 by default.
- Command 0x0E (gyro-stabilised Euler angles) returns 11 bytes: 0x0E, roll s16, pitch s16,
  yaw s16, timer u16, checksum u16, all big-endian. Degrees = raw * 360/65536.
- Checksum = (byte 0 + the sum of the big-endian u16 words from byte 1 up to the checksum) & 0xFFFF.
- Continuous mode: ``10 00 <cmd>`` starts streaming replies to <cmd>; ``10 00 00`` stops it.

Worked example: ``0e 071c fc72 4000 04d2 486e`` is roll 9.998, pitch -4.999, yaw 90 degrees.
"""

from __future__ import annotations

import math
import struct

from mas.inclinometer.attitude import DeviceAttitude, ParserStats
from mas.inclinometer.framing import FrameScanner

BAUD = 38400
CMD_GYRO_EULER = 0x0E
EULER_REPLY_LEN = 11
POLL_EULER = bytes([CMD_GYRO_EULER])
START_CONTINUOUS = bytes([0x10, 0x00, CMD_GYRO_EULER])
STOP_CONTINUOUS = bytes([0x10, 0x00, 0x00])

_SCALE = 360.0 / 65536.0  # degrees per count
_REPLY = struct.Struct(">BhhhHH")


def checksum(frame: bytes | bytearray | memoryview) -> int:
    """The 3DM-GX1 checksum of a whole frame (its last two bytes are the checksum itself)."""
    total = frame[0]
    for i in range(1, len(frame) - 2, 2):
        total += (frame[i] << 8) | frame[i + 1]
    return total & 0xFFFF


def _to_counts(angle_rad: float) -> int:
    raw = round(math.degrees(angle_rad) / _SCALE)
    return ((raw + 32768) % 65536) - 32768  # wrap into s16: the device reports +-180 degrees


def encode_euler(roll_rad: float, pitch_rad: float, yaw_rad: float, timer_ticks: int = 0) -> bytes:
    """The 11-byte reply to 0x0E for these device-frame angles (used by the emulator and tests)."""
    body = _REPLY.pack(
        CMD_GYRO_EULER,
        _to_counts(roll_rad),
        _to_counts(pitch_rad),
        _to_counts(yaw_rad),
        timer_ticks & 0xFFFF,
        0,
    )
    return body[:-2] + struct.pack(">H", checksum(body))


def decode_euler(frame: bytes | bytearray | memoryview) -> DeviceAttitude:
    """Decode one checked 11-byte 0x0E reply."""
    _, roll, pitch, yaw, timer, _ = _REPLY.unpack(bytes(frame))
    return DeviceAttitude(
        math.radians(roll * _SCALE), math.radians(pitch * _SCALE), math.radians(yaw * _SCALE), timer
    )


class Gx1Parser:
    """Byte-stream parser for 0x0E replies, polled or continuous.

    ``feed`` accepts any chunking (single bytes, split or merged frames). A byte that cannot start
    a frame is discarded and counted; a candidate frame with a bad checksum is counted and only its
    first byte is dropped, so a real frame starting inside it is still found (FrameScanner).
    """

    def __init__(self) -> None:
        self.stats = ParserStats()
        self._frames = FrameScanner(
            POLL_EULER, EULER_REPLY_LEN, _reply_length, _checksum_ok, self.stats
        )

    def feed(self, data: bytes | bytearray | memoryview) -> list[DeviceAttitude]:
        out = [decode_euler(frame) for frame in self._frames.feed(data)]
        self.stats.samples += len(out)
        return out

    @property
    def pending_bytes(self) -> int:
        """Bytes held while waiting for the rest of a frame."""
        return self._frames.pending_bytes


def _reply_length(_buf: bytearray, _start: int) -> int:
    return EULER_REPLY_LEN


def _checksum_ok(frame: bytes) -> bool:
    return checksum(frame) == ((frame[-2] << 8) | frame[-1])
