"""MIP framing (3DM-GX3/4/5): Fletcher-16, the filter Euler field, and resynchronisation."""

import math
import struct

from mas.inclinometer import mip
from mas.inclinometer.mip import MipParser


def test_fletcher16_matches_a_hand_sum():
    """ck1 is the byte sum, ck2 the sum of running sums, both mod 256."""
    data = bytes([0x75, 0x65, 0x01, 0x02, 0x02, 0x06])
    a = b = 0
    for x in data:
        a = (a + x) % 256
        b = (b + a) % 256
    assert mip.fletcher16(data) == (a, b)
    assert data + bytes((a, b)) == mip.RESUME


def test_euler_field_round_trips_with_and_without_valid_flag():
    """0x82/0x05 with three big-endian f32 radians decodes, with or without the u16 valid flag."""
    for valid in (True, None):
        (s,) = MipParser().feed(mip.encode_euler(0.1, -0.2, 0.3, valid=valid))
        assert math.isclose(s.roll_rad, 0.1, rel_tol=1e-6)
        assert math.isclose(s.pitch_rad, -0.2, rel_tol=1e-6)
        assert s.timer_ticks is None


def test_field_layout_is_big_endian_f32():
    """The field holds struct '>fff' right after its length and descriptor bytes."""
    pkt = mip.encode_euler(1.0, 2.0, 3.0, valid=None)
    assert pkt[:4] == bytes([0x75, 0x65, 0x82, 14])
    assert pkt[4:6] == bytes([14, 0x05])
    assert struct.unpack(">fff", pkt[6:18]) == (1.0, 2.0, 3.0)


def test_invalid_flag_and_other_packets_are_counted_not_emitted():
    """A zero valid flag counts as invalid; an ACK packet counts as another packet."""
    p = MipParser()
    assert p.feed(mip.encode_euler(0.1, 0.1, 0.1, valid=False) + mip.encode_ack(6)) == []
    assert p.stats.invalid_samples == 1 and p.stats.other_packets == 1


def test_resync_and_checksum_errors():
    """Garbage (including a lone sync byte) is skipped and a corrupted packet counted."""
    good = mip.encode_euler(0.2, 0.0, 0.0)
    bad = good[:-1] + bytes([good[-1] ^ 0xFF])
    p = MipParser()
    out = p.feed(b"\x00\x75\x11" + bad + good)
    assert len(out) == 1
    assert p.stats.checksum_errors == 1
    assert p.stats.discarded_bytes >= 3


def test_byte_by_byte():
    """One byte at a time decodes the same packets."""
    stream = mip.encode_euler(0.3, 0.1, 0.0) * 2
    p = MipParser()
    out = [s for b in stream for s in p.feed(bytes([b]))]
    assert len(out) == 2 and p.pending_bytes == 0
