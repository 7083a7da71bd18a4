"""The frame scanner both MicroStrain parsers share: every byte is accounted for."""

from hypothesis import given, settings
from hypothesis import strategies as st

from mas.inclinometer import gx1, mip
from mas.inclinometer.gx1 import Gx1Parser
from mas.inclinometer.mip import MipParser

FRAMES: dict[str, tuple[type[Gx1Parser] | type[MipParser], bytes]] = {
    "gx1": (Gx1Parser, gx1.encode_euler(0.1, -0.2, 0.3, 7)),
    "mip": (MipParser, mip.encode_euler(0.1, -0.2, 0.3)),
}


@settings(max_examples=60, deadline=None)
@given(
    kind=st.sampled_from(sorted(FRAMES)),
    pieces=st.lists(st.one_of(st.just(None), st.binary(min_size=1, max_size=9)), max_size=8),
    clean=st.booleans(),
    cut=st.integers(1, 7),
)
def test_every_byte_is_a_frame_discarded_or_pending(kind, pieces, cut, clean):
    """Frames between arbitrary junk, fed in arbitrary chunks: the bytes of emitted frames,
    the discarded and the pending bytes add up to everything fed; junk with no sync byte in it
    loses no frame."""
    parser_cls, frame = FRAMES[kind]
    if clean:
        pieces = [p if p is None else p.replace(b"\x0e", b"").replace(b"\x75", b"") for p in pieces]
    stream = b"".join(frame if p is None else p for p in pieces)
    p = parser_cls()
    n = 0
    for i in range(0, len(stream), cut):
        n += len(p.feed(stream[i : i + cut]))
    assert n * len(frame) + p.stats.discarded_bytes + p.pending_bytes == len(stream)
    if clean:
        assert n == pieces.count(None) and p.pending_bytes == 0


def test_split_mip_sync_is_kept_for_the_next_chunk():
    """A chunk ending in the first sync byte keeps it: the packet completed next is found."""
    packet = mip.encode_euler(0.1, -0.2, 0.3)
    p = MipParser()
    assert p.feed(b"\x00" + packet[:1]) == [] and p.stats.discarded_bytes == 1
    assert len(p.feed(packet[1:])) == 1 and p.pending_bytes == 0
