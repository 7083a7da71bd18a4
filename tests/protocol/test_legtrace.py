"""The link adapters' leg trace: off by default, a file per role when asked, kernel stamps on
the monotonic clock."""

from __future__ import annotations

import json
import socket
import time
from pathlib import Path

import pytest

from protocol import legtrace


def test_off_unless_the_environment_names_a_file(monkeypatch: pytest.MonkeyPatch) -> None:
    """Without TURNOVER_GUARD_LEG_TRACE no trace exists (the adapters then do nothing extra)."""
    monkeypatch.delenv(legtrace.ENV, raising=False)
    assert legtrace.from_env("mas") is None


def test_rows_are_written_to_the_role_file(tmp_path: Path) -> None:
    """dump() writes every added row, in order, to PREFIX.ROLE.json."""
    trace = legtrace.LegTrace(str(tmp_path / "legs.rcs.json"))
    trace.add("rcs_rx", 7, 1.0, None, 1.5)
    trace.add("rcs_rx", 8, 2.0, 2.1, 2.5)
    trace.dump()
    doc = json.loads((tmp_path / "legs.rcs.json").read_text())
    assert doc["clock"] == "monotonic"
    assert doc["rows"] == [["rcs_rx", 7, 1.0, None, 1.5], ["rcs_rx", 8, 2.0, 2.1, 2.5]]


def test_from_env_names_the_file_after_the_role(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The environment's prefix plus the role names the file."""
    monkeypatch.setenv(legtrace.ENV, str(tmp_path / "run"))
    trace = legtrace.from_env("mas")
    assert trace is not None
    assert trace.path == str(tmp_path / "run.mas.json")


def test_kernel_stamp_is_the_datagram_arrival_on_the_monotonic_clock() -> None:
    """After a datagram is read, the socket's kernel stamp lies between its send and its read
    on time.monotonic (the first read only switches stamping on)."""
    trace = legtrace.LegTrace("/dev/null")
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        rx.bind(("127.0.0.1", 0))
        rx.settimeout(2.0)
        tx.sendto(b"a", rx.getsockname())
        rx.recv(16)
        trace.kernel_rx_s(rx)  # switches stamping on
        before = time.monotonic()
        tx.sendto(b"b", rx.getsockname())
        rx.recv(16)
        after = time.monotonic()
        stamp = trace.kernel_rx_s(rx)
    finally:
        rx.close()
        tx.close()
    if stamp is None:
        pytest.skip("SIOCGSTAMPNS not available here")
    # the clocks' offset is read per call; NTP slewing between the reads is far below 50 ms
    assert before - 0.05 <= stamp <= after + 0.05
