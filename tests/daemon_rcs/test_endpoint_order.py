"""The RCS endpoint sends a call's datagrams before its ``after`` hook runs (the command that
answers a terrain packet waits for no bookkeeping), and a failing hook sends nothing less."""

from __future__ import annotations

from typing import Any

from rcs.config import RcsConfig
from rcs.core import RcsCore
from rcs.daemon.endpoint import RcsEndpoint
from tests.daemon_rcs.helpers import MAS, PSK


class RecordingTransport:
    """A connected datagram transport that keeps what is sent."""

    def __init__(self) -> None:
        self.sent: list[bytes] = []

    def sendto(self, data: bytes, addr: Any = None) -> None:
        self.sent.append(data)

    def get_extra_info(self, name: str, default: Any = None) -> Any:
        return default

    def close(self) -> None:
        pass


async def test_datagrams_leave_before_the_after_hook() -> None:
    """The handshake datagram of start() is already sent when `after` runs."""
    transport = RecordingTransport()
    seen: list[int] = []
    ep = RcsEndpoint(
        RcsCore(RcsConfig(), PSK, MAS), MAS, after=lambda now: seen.append(len(transport.sent))
    )
    ep.connection_made(transport)  # type: ignore[arg-type]
    ep.start()
    assert seen == [1] and len(transport.sent) == 1
    ep.close()


async def test_a_failing_after_hook_is_counted_and_the_datagrams_still_leave() -> None:
    """An exception in `after` is counted as an internal error; the datagram went out anyway."""
    transport = RecordingTransport()

    def broken(now: float) -> None:
        raise RuntimeError("bug")

    ep = RcsEndpoint(RcsCore(RcsConfig(), PSK, MAS), MAS, after=broken)
    ep.connection_made(transport)  # type: ignore[arg-type]
    ep.start()
    assert len(transport.sent) == 1 and ep.internal_errors == 1
    ep.close()
