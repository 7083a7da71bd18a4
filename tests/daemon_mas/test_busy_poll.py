"""MasLinkAdapter.await_answer: polls for the answer only when one can come."""

from __future__ import annotations

import pytest

from mas.config import MasConfig
from mas.core import MasCore
from mas.daemon.udp import open_mas_socket
from protocol.busypoll import can_poll

PSK = bytes(range(32))


async def test_no_poll_without_a_session_or_while_the_link_is_cut() -> None:
    """Before any handshake, or while the scenario's link_drop blocks the socket, await_answer
    returns False at once and no poll runs (polling for nothing would only burn the CPU)."""
    if not can_poll():
        pytest.skip("busy polling needs two CPUs")
    cut = [False]
    adapter = await open_mas_socket(
        MasCore(MasConfig(), PSK), ("127.0.0.1", 0), blocked=lambda: cut[0], poll_window_s=0.003
    )
    try:
        assert adapter.poller is not None and adapter.poll_stats is not None
        assert adapter.await_answer(0.0) is False
        cut[0] = True
        assert adapter.await_answer(0.0) is False
        assert adapter.poll_stats.polls == 0
    finally:
        adapter.close()
    assert adapter.poll_stats is not None  # kept for the report
    assert adapter.poller is None


async def test_a_zero_window_means_no_poller() -> None:
    """busy_poll_s = 0: no poller, no stats, and await_answer is a no-op."""
    adapter = await open_mas_socket(MasCore(MasConfig(), PSK), ("127.0.0.1", 0), poll_window_s=0.0)
    try:
        assert adapter.poller is None and adapter.poll_stats is None
        assert adapter.await_answer(0.0) is False
    finally:
        adapter.close()
