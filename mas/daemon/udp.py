"""The MAS's UDP socket around MasCore: datagrams in, the link's datagrams out, its timers.

protocol.udp.LinkEndpoint wraps a bare Link and consumes its events; the MAS must go through
MasCore instead (the core consumes the events: Connected, ConnectionLost, Command, EStop), so
this adapter feeds ``core.receive_datagram`` / ``core.handle_timer`` and sends
``core.link.datagrams_to_send(now)`` after every call, keeping one ``loop.call_at`` timer armed
at ``core.link.get_timer()``. Nothing from the network escapes: the link counts bad input and
never raises, and the adapter also catches anything else so the daemon stays up.

``blocked`` (loopback mode: the scenario's ``link_drop`` fault) drops every datagram in both
directions while it returns True, as a cable pulled out would.

With ``poll_window_s`` > 0 (``[link] busy_poll_s``) :meth:`MasLinkAdapter.await_answer`, called
right after each terrain packet has left, polls the socket until the command answering it has
arrived or the window closed (protocol.busypoll): the answer is handled microseconds after it
lands instead of after the event loop's wake-up.
"""

from __future__ import annotations

import asyncio
import errno
from collections.abc import Callable
from typing import cast

import structlog

from mas.core import MasCore
from protocol import legtrace
from protocol.busypoll import PollStats, SocketPoller
from protocol.events import Address
from protocol.link import LinkState
from protocol.udp import LinkSocketError

log = structlog.get_logger(__name__)


class MasLinkAdapter(asyncio.DatagramProtocol):
    def __init__(
        self,
        core: MasCore,
        *,
        blocked: Callable[[], bool] | None = None,
        poll_window_s: float = 0.0,
    ) -> None:
        self.core = core
        self.blocked = blocked
        self.poll_window_s = poll_window_s
        self.poller: SocketPoller | None = None
        self.poll_stats: PollStats | None = None  # kept after close, for the report
        self._answers_before = 0
        self._transport: asyncio.DatagramTransport | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._timer: asyncio.TimerHandle | None = None
        self._timer_at: float | None = None
        self._state = core.link.state
        self._session: int | None = None
        self.dropped_in = 0  # by `blocked`
        self.dropped_out = 0
        self.socket_errors = 0
        self.internal_errors = 0
        self.trace = legtrace.from_env("mas")
        # called when the first command answering a terrain packet arrived (the motor kick)
        self.on_answer: Callable[[], None] | None = None

    # --- asyncio callbacks -------------------------------------------------------------------

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self._transport = cast(asyncio.DatagramTransport, transport)
        self._loop = asyncio.get_running_loop()
        self.poller = SocketPoller.for_window(transport, self.poll_window_s)
        if self.poller is not None:
            self.poll_stats = self.poller.stats

    def datagram_received(self, data: bytes, addr: Address) -> None:
        if self.blocked is not None and self.blocked():
            self.dropped_in += 1
            return
        now = self._now()
        trace = self.trace
        kernel = None
        if trace is not None and self._transport is not None:
            kernel = trace.kernel_rx_s(self._transport.get_extra_info("socket"))
        answers = self.core.stats.response_ms  # grows by one when a packet's answer arrives
        answered = len(answers)
        try:
            self.core.receive_datagram(data, addr, now)
        except Exception:  # the link never raises on input; this guards the contract anyway
            self.internal_errors += 1
            log.exception("link receive failed", peer=str(addr))
        self.flush(now)
        if len(answers) > answered:
            if self.on_answer is not None:
                self.on_answer()
            if trace is not None:
                trace.add("mas_rx", -1, kernel, now, answers[-1])

    def error_received(self, exc: Exception) -> None:
        # e.g. ICMP port unreachable after the RCS went away: the link times out by itself
        self.socket_errors += 1
        log.debug("link socket error", error=str(exc))

    def connection_lost(self, exc: Exception | None) -> None:
        self._cancel_timer()
        self._transport = None
        self._close_poller()

    # --- API ---------------------------------------------------------------------------------

    @property
    def local_address(self) -> Address:
        assert self._transport is not None, "not open"
        return cast(Address, self._transport.get_extra_info("sockname"))

    def flush(self, now: float | None = None) -> None:
        """Send what the link queued and re-arm its timer (after publish, receive, timer)."""
        t = self._now() if now is None else now
        transport = self._transport
        for data, addr in self.core.link.datagrams_to_send(t):
            if transport is None:
                break
            if self.blocked is not None and self.blocked():
                self.dropped_out += 1
                continue
            try:
                transport.sendto(data, addr)
            except OSError as e:
                self.socket_errors += 1
                log.debug("link send failed", error=str(e))
        self._note_state()
        self._arm_timer()

    def await_answer(self, sent_s: float) -> bool:
        """Poll for the command answering the terrain packet that left at ``sent_s``, until it
        came (True) or ``poll_window_s`` after ``sent_s`` (False; the event loop then takes it
        whenever it comes). No poll without a session, while the link is cut, or while the
        link's round trip is longer than the window (see :func:`answer_can_come`)."""
        poller = self.poller
        if poller is None:
            return False
        link = self.core.link
        if not answer_can_come(
            link.state is LinkState.ESTABLISHED,
            self.blocked is not None and self.blocked(),
            link.rtt_smoothed_s,
            self.poll_window_s,
        ):
            poller.stats.skipped += 1
            return False
        self._answers_before = len(self.core.stats.response_ms)
        return poller.poll(sent_s + self.poll_window_s, self._polled)

    def close(self) -> None:
        self._cancel_timer()
        if self._transport is not None:
            self._transport.close()
            self._transport = None
        self._close_poller()

    # --- internals ---------------------------------------------------------------------------

    def _now(self) -> float:
        return (self._loop or asyncio.get_running_loop()).time()

    def _polled(self, data: bytes, addr: Address) -> bool:
        self.datagram_received(data, addr)
        return len(self.core.stats.response_ms) > self._answers_before

    def _close_poller(self) -> None:
        if self.poller is not None:
            self.poller.close()
            self.poller = None

    def _note_state(self) -> None:
        link = self.core.link
        state, session = link.state, link.session_id
        if state is self._state and session == self._session:
            return
        if state is LinkState.ESTABLISHED:
            log.info(
                "link established",
                session=f"{session:08x}" if session is not None else None,
                peer=str(link.peer),
            )
        elif state is LinkState.LOST:
            log.warning("link lost", peer=str(link.peer))
        self._state, self._session = state, session

    def _on_timer(self) -> None:
        self._timer = None
        self._timer_at = None
        now = self._now()
        try:
            self.core.handle_timer(now)
        except Exception:
            self.internal_errors += 1
            log.exception("link timer failed")
        self.flush(now)

    def _arm_timer(self) -> None:
        when = self.core.link.get_timer()
        if when == self._timer_at:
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


def answer_can_come(established: bool, blocked: bool, rtt_s: float | None, window_s: float) -> bool:
    """Whether polling for a terrain packet's answer can pay: a session, the link not cut, and a
    link whose smoothed round trip fits in the window. On a slower link (a radio hop of several
    milliseconds) every poll would run its whole window for nothing, so the MAS sleeps instead."""
    return established and not blocked and (rtt_s is None or rtt_s < window_s)


async def open_mas_socket(
    core: MasCore,
    listen: tuple[str, int],
    *,
    blocked: Callable[[], bool] | None = None,
    poll_window_s: float = 0.0,
) -> MasLinkAdapter:
    """Bind the MAS's UDP socket (port 0 = ephemeral). LinkSocketError (exit 2) on failure."""
    loop = asyncio.get_running_loop()
    adapter = MasLinkAdapter(core, blocked=blocked, poll_window_s=poll_window_s)
    try:
        await loop.create_datagram_endpoint(lambda: adapter, local_addr=listen)
    except OSError as e:
        reason = e.strerror or str(e)
        fix = "check [link] listen or --listen (HOST:PORT of this machine)"
        if e.errno == errno.EADDRINUSE:
            fix = "another process uses that port: stop it (is a MAS already running?) or choose another"
        raise LinkSocketError(
            f"cannot listen on {listen[0]}:{listen[1]}: {reason}; {fix}"
        ) from None
    return adapter
