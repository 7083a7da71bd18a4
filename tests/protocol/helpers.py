"""Helpers for the link tests: deterministic randomness, taps, and a tiny router."""

from __future__ import annotations

import random
from collections.abc import Callable

from protocol.codec import HEADER
from protocol.events import Address, Event
from protocol.link import Link, LinkConfig, LinkState
from protocol.messages import MsgType
from protocol.virtualnet import CLIENT_ADDR, SERVER_ADDR, Impairment, VirtualNetwork, drain

PSK = bytes(range(32))
OTHER_PSK = bytes(range(1, 33))


def seeded_bytes(seed: int) -> Callable[[int], bytes]:
    rng = random.Random(seed)
    return rng.randbytes


def msg_type(datagram: bytes) -> MsgType:
    return MsgType(HEADER.unpack_from(datagram)[1])


def session_of(datagram: bytes) -> int:
    return int(HEADER.unpack_from(datagram)[2])


class Tap:
    """An eavesdropper's recording of one direction; can also drop chosen datagrams."""

    def __init__(self, inner: Impairment | None = None) -> None:
        self.seen: list[bytes] = []
        self.inner = inner
        self.drop: Callable[[bytes], bool] = lambda d: False
        self.dropped: list[bytes] = []

    def process(self, datagram: bytes, now: float) -> list[tuple[float, bytes]]:
        self.seen.append(datagram)
        if self.drop(datagram):
            self.dropped.append(datagram)
            return []
        return self.inner.process(datagram, now) if self.inner else [(now, datagram)]


def state_of(link: Link) -> LinkState:
    """The link's state (a call, so the type checker does not pin it after an assert)."""
    return link.state


def make_net(
    *,
    config: LinkConfig | None = None,
    c2s: Impairment | None = None,
    s2c: Impairment | None = None,
    seed: int = 1,
    client_psk: bytes = PSK,
) -> VirtualNetwork:
    client = Link.client(client_psk, SERVER_ADDR, config, random_bytes=seeded_bytes(seed))
    server = Link.server(PSK, config, random_bytes=seeded_bytes(seed + 1000))
    return VirtualNetwork(client, server, c2s=c2s, s2c=s2c)


def connect(net: VirtualNetwork, until: float = 0.5) -> tuple[list[Event], list[Event]]:
    net.client.connect(net.now)
    net.run_until(until)
    assert state_of(net.client) is LinkState.ESTABLISHED
    assert state_of(net.server) is LinkState.ESTABLISHED
    return drain(net.client), drain(net.server)


class Router:
    """Instant delivery between one server and several clients, routed by address."""

    def __init__(self, server: Link, clients: dict[Address, Link]) -> None:
        self.server = server
        self.clients = clients
        self.hold: Callable[[bytes, Address], bool] = lambda d, src: False
        self.held: list[tuple[bytes, Address]] = []

    def pump(self, now: float) -> None:
        for _ in range(20):
            moved = False
            for addr, link in self.clients.items():
                for d, _dst in link.datagrams_to_send(now):
                    moved = True
                    if self.hold(d, addr):
                        self.held.append((d, addr))
                    else:
                        self.server.receive_datagram(d, addr, now)
            for d, dst in self.server.datagrams_to_send(now):
                moved = True
                if dst in self.clients:
                    self.clients[dst].receive_datagram(d, SERVER_ADDR, now)
            if not moved:
                return


__all__ = ["CLIENT_ADDR", "OTHER_PSK", "PSK", "SERVER_ADDR", "Router", "Tap", "connect", "make_net"]
