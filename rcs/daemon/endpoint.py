"""The RCS's UDP adapter: datagrams and timers for the sans-IO RcsCore, on asyncio.

It feeds received datagrams and ``loop.time()`` to the core, sends what the core's link queues
(``core.link.datagrams_to_send``) on a connected UDP socket, and keeps one ``loop.call_at``
timer armed at ``core.get_timer()`` (link timers and the command stream every T_s/2). Before
every core call it runs ``before(now)``, which sets the operator's intent for that instant, so
each decision uses the input as it is at that moment; ``after(now)`` runs once the call's
datagrams are sent (the command answering a terrain packet waits for nothing else). Nothing from
the network, and no bug in a hook, escapes into the event loop: errors are counted and logged, and
the timer is re-armed.

With ``poll_window_s`` > 0 (``[link] busy_poll_s``) the endpoint predicts when the next terrain
packet may arrive first (protocol.arrival, from the cycle numbers and arrival times so far) and
polls the socket from just before then until it came or the window closed (protocol.busypoll):
the packet is decided microseconds after it lands, on a CPU that is already awake.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from typing import cast

import structlog

from protocol import legtrace
from protocol.arrival import ArrivalPredictor
from protocol.busypoll import PollStats, SocketPoller
from protocol.events import Address
from protocol.udp import LinkSocketError
from rcs.core import RcsCore

log = structlog.get_logger(__name__)

# The poll's timer is set this long before the earliest predicted arrival: epoll waits in whole
# milliseconds (asyncio rounds the timeout up), so the timer fires up to 1 ms late, plus the
# loop's own wake-up (~0.1-0.2 ms). With 0.5 ms a fifth of the packets came before the poll.
POLL_LEAD_S = 0.0012


class RcsEndpoint(asyncio.DatagramProtocol):
    """The RcsCore on a UDP socket connected to the MAS. Create with :func:`open_endpoint`."""

    def __init__(
        self,
        core: RcsCore,
        peer: Address,
        *,
        before: Callable[[float], None] | None = None,
        after: Callable[[float], None] | None = None,
        poll_window_s: float = 0.0,
    ) -> None:
        self.core = core
        self.peer = peer
        self._before = before
        self._after = after
        self.poll_window_s = poll_window_s
        self.poller: SocketPoller | None = None
        self.poll_stats: PollStats | None = None  # kept after close, for the report
        self.arrivals = ArrivalPredictor(core.cfg.link.cycle_period_s)  # one packet per T_s
        self._poll: asyncio.TimerHandle | None = None
        self._received_before = 0
        self._transport: asyncio.DatagramTransport | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._timer: asyncio.TimerHandle | None = None
        self._timer_at: float | None = None
        self.socket_errors = 0
        self.internal_errors = 0
        self.closed = False
        self.trace = legtrace.from_env("rcs")
        self._t_called: float | None = None

    # --- asyncio callbacks ----------------------------------------------------------------------

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self._transport = cast(asyncio.DatagramTransport, transport)
        self._loop = asyncio.get_running_loop()
        self.poller = SocketPoller.for_window(transport, self.poll_window_s)
        if self.poller is not None:
            self.poll_stats = self.poller.stats

    def datagram_received(self, data: bytes, addr: Address) -> None:
        now = self.now()
        trace = self.trace
        stats = self.core.stats
        before = stats.telemetry_received
        kernel = None
        if trace is not None and self._transport is not None:
            kernel = trace.kernel_rx_s(self._transport.get_extra_info("socket"))
        self._guarded(lambda: self.core.receive_datagram(data, addr, now), now)
        if stats.telemetry_received == before:
            return
        rx = self.core.latest
        if rx is None:
            return
        t = rx.telemetry
        if trace is not None:
            trace.add("rcs_rx", t.cycle, t.mas_time_s, kernel, now, self._t_called, self.now())
        if self.poller is not None:
            self.arrivals.observe(t.cycle, now)
            self._schedule_poll(now)

    def error_received(self, exc: Exception) -> None:
        # ICMP port unreachable while the MAS is down: normal, the link times out by itself
        self.socket_errors += 1
        log.debug("rcs_socket_error", error=str(exc))

    def connection_lost(self, exc: Exception | None) -> None:
        self._cancel_timer()
        self._cancel_poll()  # the socket is gone: nothing to poll
        self._transport = None

    # --- API --------------------------------------------------------------------------------

    def now(self) -> float:
        loop = self._loop or asyncio.get_running_loop()
        return loop.time()

    def start(self) -> float:
        """Start the handshake; returns the start time on the loop's clock."""
        now = self.now()
        self._guarded(lambda: self.core.connect(now), now)
        return now

    def close(self) -> None:
        self.closed = True
        self._cancel_timer()
        self._cancel_poll()
        if self._transport is not None:
            self._transport.close()
            self._transport = None
        if self.poller is not None:
            self.poller.close()
            self.poller = None

    # --- internals ----------------------------------------------------------------------------

    def _guarded(self, call: Callable[[], None], now: float) -> None:
        try:
            if self._before is not None:
                self._before(now)
            call()
        except Exception:  # a bug must not stop the command stream; the MAS watchdog is the net
            self.internal_errors += 1
            log.exception("rcs_core_call_failed")
        if self.trace is not None:
            self._t_called = self.now()
        self._pump(now)  # the command leaves first: what `after` does can wait
        if self._after is not None:
            try:
                self._after(now)
            except Exception:
                self.internal_errors += 1
                log.exception("rcs_core_call_failed")

    def _schedule_poll(self, now: float) -> None:
        """Poll for the next terrain packet from just before it may first arrive."""
        self._cancel_poll()
        due = self.arrivals.next_due()
        if due is None or self._loop is None:
            return
        start = due[1] - POLL_LEAD_S
        if start > now:
            self._poll = self._loop.call_at(start, self._run_poll, start + self.poll_window_s)

    def _run_poll(self, until: float) -> None:
        self._poll = None
        poller = self.poller
        if poller is None or self.closed:
            return
        self._received_before = self.core.stats.telemetry_received
        poller.poll(until, self._polled)

    def _polled(self, data: bytes, addr: Address) -> bool:
        self.datagram_received(data, addr)
        return self.core.stats.telemetry_received > self._received_before

    def _cancel_poll(self) -> None:
        if self._poll is not None:
            self._poll.cancel()
            self._poll = None

    def _on_timer(self) -> None:
        self._timer = None
        self._timer_at = None
        now = self.now()
        self._guarded(lambda: self.core.handle_timer(now), now)

    def _pump(self, now: float) -> None:
        transport = self._transport
        try:
            out = self.core.link.datagrams_to_send(now)
        except Exception:
            self.internal_errors += 1
            log.exception("rcs_link_send_failed")
            out = []
        for data, _addr in out:
            if transport is None or self.closed:
                break
            try:
                transport.sendto(data)
            except OSError as e:
                self.socket_errors += 1
                log.debug("rcs_send_failed", error=str(e))
        self._arm_timer()

    def _arm_timer(self) -> None:
        if self.closed:
            return
        when = self.core.get_timer()
        if when == self._timer_at and self._timer is not None:
            return
        self._cancel_timer()
        if when is not None and self._loop is not None and self._transport is not None:
            self._timer = self._loop.call_at(when, self._on_timer)
            self._timer_at = when

    def _cancel_timer(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
        self._timer = None
        self._timer_at = None


async def open_endpoint(
    core: RcsCore,
    peer: tuple[str, int],
    *,
    before: Callable[[float], None] | None = None,
    after: Callable[[float], None] | None = None,
    poll_window_s: float = 0.0,
) -> RcsEndpoint:
    """A connected UDP socket to the MAS at ``peer`` driving ``core`` (not started yet)."""
    loop = asyncio.get_running_loop()
    ep = RcsEndpoint(core, peer, before=before, after=after, poll_window_s=poll_window_s)
    try:
        await loop.create_datagram_endpoint(lambda: ep, remote_addr=peer)
    except OSError as e:
        raise LinkSocketError(
            f"cannot reach {peer[0]}:{peer[1]}: {e.strerror or e}; check --peer / [link] peer "
            "(HOST:PORT of the MAS)"
        ) from None
    return ep
