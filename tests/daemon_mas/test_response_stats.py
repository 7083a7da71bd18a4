"""The MAS report's response times: each terrain packet to the first command answering it."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest

from tests.daemon_mas.conftest import connected_station, running_daemon

pytestmark = pytest.mark.e2e


async def test_report_counts_one_response_per_answered_packet(
    flat_scenario: Path, key_file: Path
) -> None:
    """A station streaming commands answers packets within its T_s/2 stream period; the report
    has one response per answered packet, never more than the packets sent."""
    async with running_daemon(flat_scenario, key_file) as d:
        assert d.core is not None
        async with connected_station(d, key_file):
            await asyncio.sleep(1.0)
        report = d.report()
    assert report is not None
    assert 5 <= report["responses"] <= report["cycles"]
    # the stream's half period (50 ms) plus slack for a shared machine
    assert 0.0 <= report["response_ms_p50"] <= report["response_ms_max"] <= 50.0 + 200.0
