"""Two links joined in memory, in virtual time, through optional fault models (no sockets).

Tests and the virtual-time runner use it to run the real link code without a clock::

    net = VirtualNetwork(Link.client(psk, SERVER_ADDR), Link.server(psk), c2s=..., s2c=...)
    net.client.connect(net.now)
    net.run_until(1.0)              # deliveries and link timers, in time order
    net.client.send(Command(...), net.now)
    net.run_until(1.05)
    events = drain(net.server)
"""

from __future__ import annotations

import heapq
from typing import Final, Protocol

from protocol.events import Address, Event
from protocol.link import Link

CLIENT_ADDR: Final[Address] = ("10.0.0.2", 40000)
SERVER_ADDR: Final[Address] = ("10.0.0.1", 47800)
_MAX_STEPS_AT_ONE_TIME: Final = 100_000


class Impairment(Protocol):
    """What carries one direction: protocol.faults.FaultModel, or a test's scripted fake."""

    def process(self, datagram: bytes, now: float) -> list[tuple[float, bytes]]: ...


def drain(link: Link) -> list[Event]:
    """All pending events of a link."""
    out: list[Event] = []
    while (e := link.next_event()) is not None:
        out.append(e)
    return out


class VirtualNetwork:
    def __init__(
        self,
        client: Link,
        server: Link,
        *,
        c2s: Impairment | None = None,
        s2c: Impairment | None = None,
        client_addr: Address = CLIENT_ADDR,
        server_addr: Address = SERVER_ADDR,
        start_s: float = 0.0,
    ) -> None:
        self.client = client
        self.server = server
        self.c2s = c2s
        self.s2c = s2c
        self.client_addr = client_addr
        self.server_addr = server_addr
        self.now = start_s
        self._heap: list[tuple[float, int, bool, bytes]] = []  # (at, order, to_server, data)
        self._order = 0
        self.delivered = 0

    def run_until(self, until: float) -> None:
        """Deliver datagrams and fire link timers in time order up to ``until``."""
        if until < self.now:
            raise ValueError(f"virtual time runs forward: {until} < {self.now}")
        self._collect()
        steps_here, last_t = 0, self.now
        while True:
            t = self._next_time()
            if t is None or t > until:
                break
            t = max(t, self.now)
            steps_here = steps_here + 1 if t == last_t else 0
            if steps_here > _MAX_STEPS_AT_ONE_TIME:
                raise RuntimeError(f"no progress at t={t}: a link timer does not advance")
            last_t = self.now = t
            while self._heap and self._heap[0][0] <= t:
                _, _, to_server, data = heapq.heappop(self._heap)
                self.delivered += 1
                if to_server:
                    self.server.receive_datagram(data, self.client_addr, t)
                else:
                    self.client.receive_datagram(data, self.server_addr, t)
                self._collect()
            for link in (self.client, self.server):
                timer = link.get_timer()
                if timer is not None and timer <= t:
                    link.handle_timer(t)
            self._collect()
        self.now = until

    def _next_time(self) -> float | None:
        times = [self._heap[0][0]] if self._heap else []
        for link in (self.client, self.server):
            timer = link.get_timer()
            if timer is not None:
                times.append(timer)
        return min(times) if times else None

    def _collect(self) -> None:
        for link, model, to_server in (
            (self.client, self.c2s, True),
            (self.server, self.s2c, False),
        ):
            for data, _addr in link.datagrams_to_send(self.now):
                copies = model.process(data, self.now) if model else [(self.now, data)]
                for at, payload in copies:
                    self._order += 1
                    heapq.heappush(self._heap, (at, self._order, to_server, payload))
