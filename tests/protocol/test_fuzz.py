"""Fuzzing the receive path: nothing raises, nothing unauthenticated gets through."""

from __future__ import annotations

from functools import cache

from hypothesis import given, settings
from hypothesis import strategies as st

from bench import fuzz_link
from protocol import codec
from protocol.errors import DecodeError
from protocol.messages import MsgType


@cache
def corpus() -> fuzz_link.Corpus:
    return fuzz_link.record_session(seed=3)


def test_seeded_mutation_fuzzer_rejects_everything() -> None:
    """4400 random and mutated datagrams: every one rejected, none raises, no event, links live."""
    result = fuzz_link.run(count=4400, seed=5)
    assert result["exceptions"] == 0 and result["accepted"] == 0 and result["events"] == 0
    assert result["rejected"] == 4400 and result["all_rejected"]
    assert "internal_error" not in result["by_reason"]
    assert result["links_still_established"]
    # the mutations reach every layer: size, header, session, window and tag checks
    for reason in (
        "too_short",
        "bad_version",
        "unknown_type",
        "unknown_session",
        "replay",
        "bad_tag",
    ):
        assert result["by_reason"].get(reason, 0) > 0, reason


@settings(max_examples=600, deadline=None)
@given(st.binary(max_size=260), st.booleans())
def test_random_bytes_never_accepted(data: bytes, to_server: bool) -> None:
    """Arbitrary bytes to either side are rejected and counted; no exception, no event."""
    c = corpus()
    link = c.net.server if to_server else c.net.client
    before = link.stats()
    link.receive_datagram(data, ("10.9.9.9", 9), c.net.now)
    after = link.stats()
    assert after.accepted == before.accepted
    assert after.rejected_total == before.rejected_total + 1
    assert link.next_event() is None
    assert "internal_error" not in after.rejected


@settings(max_examples=600, deadline=None)
@given(st.data())
def test_mutated_recorded_datagrams_never_accepted(data: st.DataObject) -> None:
    """Any overwrite, truncation or extension of a recorded datagram is rejected."""
    c = corpus()
    to_server = data.draw(st.booleans())
    src = c.to_server if to_server else c.to_client
    d = bytearray(data.draw(st.sampled_from(src)))
    pos = data.draw(st.integers(0, len(d) - 1))
    new = data.draw(st.binary(min_size=1, max_size=4))
    d[pos : pos + len(new)] = new
    d = d[: data.draw(st.integers(0, len(d)))] + data.draw(st.binary(max_size=8))
    link = c.net.server if to_server else c.net.client
    before = link.stats().accepted
    link.receive_datagram(bytes(d), ("10.9.9.9", 9), c.net.now)
    assert link.stats().accepted == before and link.next_event() is None


@settings(max_examples=800, deadline=None)
@given(st.sampled_from(list(MsgType)), st.binary(max_size=186))
def test_decoder_raises_only_decode_error(msg_type: MsgType, body: bytes) -> None:
    """Even behind a valid tag, any body either decodes to a valid message or raises DecodeError."""
    try:
        msg = codec.decode_body(msg_type, body)
    except DecodeError:
        return
    codec.encode_body(msg)  # anything accepted is within every range
