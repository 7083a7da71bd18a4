"""Busy polling between the real daemons: ``mas run --sim`` and ``rcs run`` over 127.0.0.1
(the loopback benchmark's session, short), with polling on (the default) and off."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench import loopback
from protocol.busypoll import can_poll
from protocol.keys import generate_key_file

pytestmark = [
    pytest.mark.e2e,
    pytest.mark.skipif(not can_poll(), reason="busy polling needs two CPUs"),
]


def _check(poll: dict[str, float] | None, window_ms: float) -> None:
    assert poll is not None
    assert poll["window_ms"] == window_ms
    assert poll["polls"] >= 20
    assert poll["hits"] >= 1  # caught while polling (how many depends on the machine's load)
    assert poll["hits"] + poll["misses"] + poll["errors"] == poll["polls"]
    assert 0.0 < poll["busy_ms_per_poll"] <= window_ms + 1.0  # bounded by the window


async def test_both_daemons_poll_for_their_datagrams_and_off_turns_it_off(tmp_path: Path) -> None:
    """By default the MAS polls for each terrain packet's answer and the RCS for each next
    terrain packet, every poll bounded by [link] busy_poll_s (3 ms); with busy_poll_s = 0
    neither polls, and the answers still come."""
    key = generate_key_file(tmp_path / "link.key")
    on = await loopback.run_session(tmp_path, key, 120, 0)
    _check(on["mas_busy_poll"], 3.0)
    _check(on["rcs_busy_poll"], 3.0)
    assert on["responses"] >= 60
    off = await loopback.run_session(tmp_path, key, 60, 1, busy_poll_s=0.0)
    assert off["mas_busy_poll"] is None and off["rcs_busy_poll"] is None
    assert off["responses"] >= 30
