"""MicroStrain MIP protocol (3DM-GX3/4/5), sans-IO: framing, Fletcher-16, and the filter Euler
angles field, behind the same parser interface as the 3DM-GX1.

A MIP packet is ``75 65 <descriptor set> <payload length> <fields> <ck1> <ck2>``; each field is
``<field length incl. these 2 bytes> <field descriptor> <data>``. The checksum is Fletcher-16 over
everything before it. The estimation-filter Euler angles are field 0x05 of descriptor set 0x82:
roll, pitch, yaw as big-endian f32 radians, followed on current firmware by a u16 valid flag
(MIP SDK ``mip_filter_euler_angles_data``); both the 12- and 14-byte forms are accepted.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Sequence

from mas.inclinometer.attitude import DeviceAttitude, ParserStats
from mas.inclinometer.framing import FrameScanner

SYNC = b"\x75\x65"
DESC_BASE = 0x01
CMD_IDLE = 0x02  # base command: stop streaming (set to idle)
CMD_RESUME = 0x06  # base command: leave idle and resume the configured data streams
DESC_FILTER = 0x82
FIELD_EULER = 0x05
FIELD_ACK = 0xF1
_HEADER = 4


def fletcher16(data: bytes | bytearray | memoryview) -> tuple[int, int]:
    """MIP's 8-bit Fletcher checksum bytes (ck1, ck2)."""
    a = b = 0
    for byte in data:
        a = (a + byte) & 0xFF
        b = (b + a) & 0xFF
    return a, b


def encode_packet(descriptor_set: int, fields: Sequence[tuple[int, bytes]]) -> bytes:
    """A complete MIP packet holding ``fields`` as (field descriptor, data) pairs."""
    payload = b"".join(bytes([len(data) + 2, desc]) + data for desc, data in fields)
    if len(payload) > 255:
        raise ValueError("MIP payload longer than 255 bytes")
    body = SYNC + bytes([descriptor_set, len(payload)]) + payload
    return body + bytes(fletcher16(body))


def encode_euler(
    roll_rad: float, pitch_rad: float, yaw_rad: float, *, valid: bool | None = True
) -> bytes:
    """A filter-data packet with one Euler field (``valid=None`` omits the valid flag)."""
    data = struct.pack(">fff", roll_rad, pitch_rad, yaw_rad)
    if valid is not None:
        data += struct.pack(">H", 1 if valid else 0)
    return encode_packet(DESC_FILTER, [(FIELD_EULER, data)])


RESUME = encode_packet(DESC_BASE, [(CMD_RESUME, b"")])
IDLE = encode_packet(DESC_BASE, [(CMD_IDLE, b"")])


def encode_ack(command: int, error: int = 0) -> bytes:
    """The device's reply to a base command: an ACK/NACK field echoing the command."""
    return encode_packet(DESC_BASE, [(FIELD_ACK, bytes([command, error]))])


class MipParser:
    """Byte-stream parser for MIP packets; emits the filter Euler angles it finds."""

    def __init__(self) -> None:
        self.stats = ParserStats()
        self._frames = FrameScanner(SYNC, _HEADER, _packet_length, _checksum_ok, self.stats)

    def feed(self, data: bytes | bytearray | memoryview) -> list[DeviceAttitude]:
        out: list[DeviceAttitude] = []
        for packet in self._frames.feed(data):
            self._packet(packet, out)
        return out

    def _packet(self, packet: bytes, out: list[DeviceAttitude]) -> None:
        desc_set = packet[2]
        payload = packet[_HEADER:-2]
        i = 0
        found = False
        while i < len(payload):
            flen = payload[i]
            if flen < 2 or i + flen > len(payload):
                # a field list that overruns its packet: drop the rest of it, counted
                if desc_set == DESC_FILTER:
                    self.stats.invalid_samples += 1
                else:
                    self.stats.other_packets += 1
                return
            fdesc = payload[i + 1]
            data = payload[i + 2 : i + flen]
            if desc_set == DESC_FILTER and fdesc == FIELD_EULER and len(data) in (12, 14):
                found = True
                roll, pitch, yaw = struct.unpack(">fff", data[:12])
                valid = len(data) == 12 or struct.unpack(">H", data[12:])[0] != 0
                if valid and all(math.isfinite(v) for v in (roll, pitch, yaw)):
                    out.append(DeviceAttitude(roll, pitch, yaw, None))
                    self.stats.samples += 1
                else:
                    self.stats.invalid_samples += 1
            i += flen
        if not found:
            self.stats.other_packets += 1

    @property
    def pending_bytes(self) -> int:
        return self._frames.pending_bytes


def _packet_length(buf: bytearray, start: int) -> int:
    return _HEADER + buf[start + 3] + 2


def _checksum_ok(packet: bytes) -> bool:
    return fletcher16(packet[:-2]) == (packet[-2], packet[-1])
