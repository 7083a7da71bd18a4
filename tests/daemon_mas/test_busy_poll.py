"""MasLinkAdapter.await_answer: polls for the answer only when one can come."""

from __future__ import annotations

import pytest

from mas.config import MasConfig
from mas.core import MasCore
from mas.daemon.udp import answer_can_come, open_mas_socket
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
        assert adapter.poll_stats.polls == 0 and adapter.poll_stats.skipped == 2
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


@pytest.mark.parametrize(
    ("established", "blocked", "rtt_s", "expected"),
    [
        (True, False, None, True),  # no round trip measured yet: try
        (True, False, 0.0007, True),  # loopback or a wire: well inside 3 ms
        (True, False, 0.005, False),  # a radio hop of 5 ms: the poll would always miss
        (False, False, 0.0007, False),  # no session
        (True, True, 0.0007, False),  # the link is cut (loopback's link_drop fault)
    ],
)
def test_polling_for_the_answer_only_where_it_can_come_in_the_window(
    established: bool, blocked: bool, rtt_s: float | None, expected: bool
) -> None:
    """The MAS polls only with a session, an uncut link and a round trip below the window."""
    assert answer_can_come(established, blocked, rtt_s, 0.003) is expected
