"""asyncio UDP adapter around the sans-IO link, for both roles.

    mas: ep = await open_server(psk, ("0.0.0.0", 47800), config, queue=events)
    rcs: ep = await open_client(psk, ("192.168.10.2", 47800), config, on_event=handle)
         ep.send(Command(...))  -> sequence number, or None while there is no session

The adapter feeds received datagrams and ``loop.time()`` to the link, sends what it queues, keeps
one ``loop.call_at`` timer armed at ``link.get_timer()``, and hands events to a callback and/or
an asyncio.Queue. Nothing from the network can raise out of it: the link counts bad input, and
the adapter also catches (and logs) anything a buggy event callback raises so the timer survives.
"""

from __future__ import annotations

import asyncio
import errno
from collections.abc import Callable
from typing import Any, cast

import structlog

from common.cli import UsageError
from protocol.events import Address, Connected, ConnectionLost, Event
from protocol.link import Link, LinkConfig, LinkState, Role
from protocol.messages import AppMessage
from protocol.stats import LinkStats

log = structlog.get_logger(__name__)


class LinkSocketError(UsageError):
    """The link's UDP socket could not be opened (address in use, bad host, ...)."""


class LinkEndpoint(asyncio.DatagramProtocol):
    """A Link on a UDP socket. Create with :func:`open_server` or :func:`open_client`."""

    def __init__(
        self,
        link: Link,
        *,
        on_event: Callable[[Event], None] | None = None,
        queue: asyncio.Queue[Event] | None = None,
    ) -> None:
        self.link = link
        self._on_event = on_event
        self._queue = queue
        self._transport: asyncio.DatagramTransport | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._timer: asyncio.TimerHandle | None = None
        self._timer_at: float | None = None
        self._connected_socket = False
        self.socket_errors = 0
        self.callback_errors = 0

    # ------------------------------------------------------------------ asyncio callbacks

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self._transport = cast(asyncio.DatagramTransport, transport)
        self._loop = asyncio.get_running_loop()
        self._connected_socket = transport.get_extra_info("peername") is not None

    def datagram_received(self, data: bytes, addr: Address) -> None:
        try:
            self.link.receive_datagram(data, addr, self._now())
        except Exception:  # the link never raises on input; this guards the contract anyway
            log.exception("link receive failed", peer=str(addr))
        self._pump()

    def error_received(self, exc: Exception) -> None:
        # e.g. ICMP port unreachable while the MAS is down: normal, the link times out by itself
        self.socket_errors += 1
        log.debug("link socket error", error=str(exc))

    def connection_lost(self, exc: Exception | None) -> None:
        self._cancel_timer()
        self._transport = None

    # ------------------------------------------------------------------ API

    @property
    def local_address(self) -> Address:
        assert self._transport is not None, "not open"
        return cast(Address, self._transport.get_extra_info("sockname"))

    @property
    def is_open(self) -> bool:
        return self._transport is not None

    def send(self, message: AppMessage) -> int | None:
        """Send now; the datagram's sequence number, or None while no session is established."""
        seq = self.link.send(message, self._now())
        self._pump()
        return seq

    def stats(self) -> LinkStats:
        return self.link.stats()

    def close(self) -> None:
        self.link.close()
        self._cancel_timer()
        if self._transport is not None:
            self._transport.close()

    def start_client(self) -> None:
        self.link.connect(self._now())
        self._pump()

    # ------------------------------------------------------------------ internals

    def _now(self) -> float:
        loop = self._loop or asyncio.get_running_loop()
        return loop.time()

    def _on_timer(self) -> None:
        self._timer = None
        self._timer_at = None
        self.link.handle_timer(self._now())
        self._pump()

    def _pump(self) -> None:
        transport = self._transport
        for data, addr in self.link.datagrams_to_send(self._now()):
            if transport is None:
                break
            try:
                if self._connected_socket:
                    transport.sendto(data)
                else:
                    transport.sendto(data, addr)
            except OSError as e:
                self.socket_errors += 1
                log.debug("link send failed", error=str(e))
        while (event := self.link.next_event()) is not None:
            self._deliver(event)
        self._arm_timer()

    def _deliver(self, event: Event) -> None:
        if isinstance(event, Connected):
            log.info(
                "link established",
                role=self.link.role.value,
                session=f"{event.session_id:08x}",
                peer=str(event.peer),
                replaced=None
                if event.replaced_session_id is None
                else f"{event.replaced_session_id:08x}",
            )
        elif isinstance(event, ConnectionLost):
            log.warning(
                "link lost",
                role=self.link.role.value,
                session=f"{event.session_id:08x}",
                silent_s=round(event.silent_s, 3),
            )
        if self._queue is not None:
            self._queue.put_nowait(event)
        if self._on_event is not None:
            try:
                self._on_event(event)
            except Exception:
                self.callback_errors += 1
                log.exception("link event callback failed", event=type(event).__name__)

    def _arm_timer(self) -> None:
        when = self.link.get_timer()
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


def _socket_error(what: str, addr: tuple[str, int], e: OSError, fix: str) -> LinkSocketError:
    reason = e.strerror or str(e)
    if e.errno == errno.EADDRINUSE:
        fix = "another process uses that port: stop it or choose another port"
    return LinkSocketError(f"cannot {what} {addr[0]}:{addr[1]}: {reason}; {fix}")


async def open_server(
    psk: bytes,
    listen: tuple[str, int],
    config: LinkConfig | None = None,
    *,
    on_event: Callable[[Event], None] | None = None,
    queue: asyncio.Queue[Event] | None = None,
    **link_kwargs: Any,
) -> LinkEndpoint:
    """The MAS side: listen on ``listen`` (port 0 = ephemeral) for one operator session."""
    loop = asyncio.get_running_loop()
    endpoint = LinkEndpoint(
        Link(Role.SERVER, psk, config, **link_kwargs), on_event=on_event, queue=queue
    )
    try:
        await loop.create_datagram_endpoint(lambda: endpoint, local_addr=listen)
    except OSError as e:
        raise _socket_error("listen on", listen, e, "check [link] listen") from None
    return endpoint


async def open_client(
    psk: bytes,
    peer: tuple[str, int],
    config: LinkConfig | None = None,
    *,
    on_event: Callable[[Event], None] | None = None,
    queue: asyncio.Queue[Event] | None = None,
    local_addr: tuple[str, int] | None = None,
    **link_kwargs: Any,
) -> LinkEndpoint:
    """The RCS side: a connected UDP socket to the MAS at ``peer``; starts the handshake."""
    loop = asyncio.get_running_loop()
    endpoint = LinkEndpoint(
        Link(Role.CLIENT, psk, config, peer=peer, **link_kwargs), on_event=on_event, queue=queue
    )
    try:
        await loop.create_datagram_endpoint(
            lambda: endpoint, remote_addr=peer, local_addr=local_addr
        )
    except OSError as e:
        raise _socket_error("reach", peer, e, "check [link] peer (HOST:PORT of the MAS)") from None
    endpoint.start_client()
    return endpoint


async def wait_established(endpoint: LinkEndpoint, timeout_s: float) -> bool:
    """Poll until the link is established or ``timeout_s`` passes (for tools and tests)."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    while loop.time() < deadline:
        if endpoint.link.state is LinkState.ESTABLISHED:
            return True
        await asyncio.sleep(0.01)
    return endpoint.link.state is LinkState.ESTABLISHED


__all__ = ["LinkEndpoint", "LinkSocketError", "open_client", "open_server", "wait_established"]
