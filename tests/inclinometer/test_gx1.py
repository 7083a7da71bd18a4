"""3DM-GX1 protocol: the worked example, checksums, and a parser that survives any byte stream."""

import math
import struct

from hypothesis import given, settings
from hypothesis import strategies as st

from mas.inclinometer import gx1
from mas.inclinometer.gx1 import Gx1Parser

WORKED = bytes.fromhex("0e071cfc72400004d2486e")


def test_worked_example_decodes():
    """`0e 071c fc72 4000 04d2 486e` is roll 9.998, pitch -4.999, yaw 90 degrees, timer 1234."""
    (s,) = Gx1Parser().feed(WORKED)
    assert round(math.degrees(s.roll_rad), 3) == 9.998
    assert round(math.degrees(s.pitch_rad), 3) == -4.999
    assert math.degrees(s.yaw_rad) == 90.0
    assert s.timer_ticks == 1234


def test_checksum_is_header_plus_big_endian_words():
    """Checksum = byte 0 + the u16 words up to the checksum, mod 2^16 (0x486e in the example)."""
    words = struct.unpack(">4H", WORKED[1:9])
    assert (WORKED[0] + sum(words)) & 0xFFFF == 0x486E == gx1.checksum(WORKED)


def test_encoder_reproduces_the_worked_example():
    """Encoding the example's angles and timer gives its exact bytes."""
    frame = gx1.encode_euler(math.radians(9.998), math.radians(-4.999), math.radians(90), 1234)
    assert frame == WORKED


def test_commands_are_the_documented_bytes():
    """Poll is 0x0E; continuous mode is `10 00 0e` to start and `10 00 00` to stop; 38400 baud."""
    assert gx1.POLL_EULER == b"\x0e"
    assert gx1.START_CONTINUOUS == b"\x10\x00\x0e"
    assert gx1.STOP_CONTINUOUS == b"\x10\x00\x00"
    assert gx1.BAUD == 38400


def test_byte_by_byte_and_merged_reads_give_the_same_samples():
    """Feeding one byte at a time or three frames at once yields identical samples."""
    stream = WORKED * 3
    p1, p2 = Gx1Parser(), Gx1Parser()
    one = [s for b in stream for s in p1.feed(bytes([b]))]
    assert one == p2.feed(stream)
    assert len(one) == 3 and p1.pending_bytes == 0


def test_resynchronises_after_garbage_and_counts_it():
    """Garbage before and between frames is discarded and counted; every frame is recovered."""
    garbage = b"\x01\x02\x03\xff\x55"
    p = Gx1Parser()
    out = p.feed(garbage + WORKED + garbage + WORKED)
    assert len(out) == 2
    assert p.stats.discarded_bytes == 2 * len(garbage)
    assert p.stats.checksum_errors == 0


def test_bad_checksum_is_counted_and_the_next_frame_still_found():
    """A corrupted frame costs one checksum error; the frame right after it is decoded."""
    bad = WORKED[:-1] + bytes([WORKED[-1] ^ 1])
    p = Gx1Parser()
    out = p.feed(bad + WORKED)
    assert len(out) == 1 and p.stats.checksum_errors == 1
    assert p.stats.samples == 1


def test_false_header_inside_garbage_does_not_swallow_a_frame():
    """A stray 0x0E just before a real frame fails its checksum and the real frame survives."""
    p = Gx1Parser()
    out = p.feed(b"\x0e\x00" + WORKED)
    assert len(out) == 1 and p.stats.checksum_errors >= 1


@settings(max_examples=60, deadline=None)
@given(
    st.lists(st.integers(-32768, 32767), min_size=3, max_size=3),
    st.binary(max_size=30),
    st.lists(st.integers(1, 7), min_size=1, max_size=20),
)
def test_any_chunking_of_garbage_and_frames_recovers_the_frame(counts, junk, cuts):
    """Whatever the garbage and the read sizes, a valid frame after it is decoded exactly."""
    angles = [math.radians(c * 360 / 65536) for c in counts]
    frame = gx1.encode_euler(angles[0], angles[1], angles[2], 77)
    stream = junk + frame + frame
    p = Gx1Parser()
    out = []
    i = 0
    for n in cuts * 20:
        out += p.feed(stream[i : i + n])
        i += n
        if i >= len(stream):
            break
    out += p.feed(stream[i:])
    assert len(out) >= 2
    last = out[-1]
    assert [
        round(math.degrees(v) * 65536 / 360) for v in (last.roll_rad, last.pitch_rad, last.yaw_rad)
    ] == counts
