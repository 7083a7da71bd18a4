"""SocketPoller on real UDP sockets (127.0.0.1), with a scripted clock that also sends."""

from __future__ import annotations

import asyncio
import os
import socket
from collections.abc import Callable, Iterator

import pytest

from protocol import busypoll
from protocol.busypoll import SocketPoller, can_poll


@pytest.fixture
def pair() -> Iterator[tuple[socket.socket, socket.socket]]:
    """(receiver, sender) on 127.0.0.1, the sender connected to the receiver."""
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    tx.connect(rx.getsockname())
    yield rx, tx
    rx.close()
    tx.close()


def collect(into: list[bytes], awaited: bytes | None = None) -> busypoll.Handler:
    """A handler that keeps every datagram and accepts ``awaited`` (any, when None)."""

    def handle(data: bytes, addr: object) -> bool:
        into.append(data)
        return awaited is None or data == awaited

    return handle


class ScriptedClock:
    """Advances 1 ms per reading; runs ``actions[n]`` when read the n-th time (0-based)."""

    def __init__(self, actions: dict[int, Callable[[], object]] | None = None) -> None:
        self.t = 0.0
        self.reads = 0
        self.actions = actions or {}

    def __call__(self) -> float:
        action = self.actions.get(self.reads)
        self.reads += 1
        if action is not None:
            action()
        self.t += 0.001
        return self.t


def test_a_queued_datagram_is_handled_at_once(pair: tuple[socket.socket, socket.socket]) -> None:
    """A datagram already waiting is handed over on the first read; the poll ends with True."""
    rx, tx = pair
    tx.send(b"terrain")
    got: list[bytes] = []
    poller = SocketPoller(rx, clock=ScriptedClock())
    assert poller.poll(1.0, collect(got)) is True
    assert got == [b"terrain"]
    assert (poller.stats.polls, poller.stats.hits, poller.stats.misses) == (1, 1, 0)


def test_it_keeps_polling_past_datagrams_that_are_not_awaited(
    pair: tuple[socket.socket, socket.socket],
) -> None:
    """Datagrams the handler declines (False) are still handled, in order, and the poll goes
    on until the awaited one comes."""
    rx, tx = pair
    tx.send(b"heartbeat")
    clock = ScriptedClock({5: lambda: tx.send(b"answer")})
    got: list[bytes] = []
    poller = SocketPoller(rx, clock=clock)
    assert poller.poll(1.0, collect(got, b"answer")) is True
    assert got == [b"heartbeat", b"answer"]
    assert poller.stats.datagrams == 2 and poller.stats.hits == 1


def test_the_window_closes_and_nothing_is_lost(pair: tuple[socket.socket, socket.socket]) -> None:
    """With nothing arriving the poll returns False once the clock passes ``until``; a datagram
    sent afterwards is still in the socket for the next reader."""
    rx, tx = pair
    clock = ScriptedClock()
    poller = SocketPoller(rx, clock=clock)
    assert poller.poll(0.010, lambda d, a: True) is False
    assert 0.010 <= clock.t <= 0.013  # it stopped right at the window's end
    assert (poller.stats.misses, poller.stats.hits) == (1, 0)
    assert poller.stats.busy_s == pytest.approx(clock.t - 0.001)
    tx.send(b"late")
    rx.settimeout(1.0)
    assert rx.recv(100) == b"late"


def test_a_socket_error_ends_the_poll(pair: tuple[socket.socket, socket.socket]) -> None:
    """ICMP port unreachable on a connected socket (the peer is gone) ends the poll with False
    and counts an error; it does not raise."""
    rx, _ = pair
    gone = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gone.bind(("127.0.0.1", 0))
    dead = gone.getsockname()
    gone.close()
    rx.connect(dead)
    rx.send(b"x")  # the kernel answers with port unreachable, reported on the next read
    poller = SocketPoller(rx, clock=ScriptedClock())
    assert poller.poll(1.0, lambda d, a: True) is False
    assert poller.stats.errors == 1


async def test_on_an_event_loop_transport_the_loop_gets_what_the_poll_did_not_take() -> None:
    """for_transport polls an asyncio transport's socket: a datagram taken by the poll never
    reaches the protocol, one sent after the poll reaches datagram_received as usual."""
    loop = asyncio.get_running_loop()
    seen: list[bytes] = []

    class Proto(asyncio.DatagramProtocol):
        def datagram_received(self, data: bytes, addr: object) -> None:
            seen.append(data)

    transport, _ = await loop.create_datagram_endpoint(Proto, local_addr=("127.0.0.1", 0))
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        poller = SocketPoller.for_transport(transport)
        assert poller is not None
        tx.sendto(b"polled", transport.get_extra_info("sockname"))
        polled: list[bytes] = []
        assert poller.poll(loop.time() + 1.0, collect(polled))
        tx.sendto(b"looped", transport.get_extra_info("sockname"))
        for _ in range(200):
            if seen:
                break
            await asyncio.sleep(0.005)
        assert polled == [b"polled"] and seen == [b"looped"]
        poller.close()
    finally:
        tx.close()
        transport.close()


def test_a_transport_without_a_socket_gives_no_poller() -> None:
    """A transport double with no socket: None, and the daemon simply does not poll."""

    class NoSocket:
        def get_extra_info(self, name: str) -> None:
            return None

    assert SocketPoller.for_transport(NoSocket()) is None


async def test_polling_needs_two_cpus_and_a_window(monkeypatch: pytest.MonkeyPatch) -> None:
    """can_poll is False when the process may use one CPU only, True with two; the daemons'
    poller (for_window) exists only with two CPUs and a window above zero."""
    loop = asyncio.get_running_loop()
    transport, _ = await loop.create_datagram_endpoint(
        asyncio.DatagramProtocol, local_addr=("127.0.0.1", 0)
    )
    try:
        monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0})
        assert can_poll() is False
        assert SocketPoller.for_window(transport, 0.003) is None
        monkeypatch.setattr(os, "sched_getaffinity", lambda pid: {0, 1})
        assert can_poll() is True
        assert SocketPoller.for_window(transport, 0.0) is None
        poller = SocketPoller.for_window(transport, 0.003)
        assert poller is not None and poller.stats.report()["window_ms"] == 3.0
        poller.close()
    finally:
        transport.close()


def test_the_report_gives_the_cost_per_poll() -> None:
    """report() carries the window and the mean busy time per poll in milliseconds."""
    st = busypoll.PollStats(polls=4, hits=3, misses=1, datagrams=5, busy_s=0.004, window_s=0.003)
    r = st.report()
    assert r["window_ms"] == 3.0 and r["busy_ms_per_poll"] == 1.0
    assert (r["polls"], r["hits"], r["misses"]) == (4, 3, 1)
    assert busypoll.PollStats().report()["busy_ms_per_poll"] == 0.0


def paying(gate: busypoll.PollGate) -> bool:
    return gate.paying  # read afresh each time (no narrowing across the calls between)


def test_the_gate_polls_while_polls_pay_and_probes_once_they_do_not() -> None:
    """With at least half of the last 20 polls catching, every chance polls; after 20 misses
    only every 10th chance does, and a probe that catches resumes polling every time."""
    gate = busypoll.PollGate(window=20, min_share=0.5, probe_every=10)
    for _ in range(10):
        assert gate.allow()
        gate.record(True)
    for _ in range(10):
        assert gate.allow()
        gate.record(False)
    assert paying(gate)  # 10 of 20 caught
    assert gate.allow()
    gate.record(False)  # 9 of 20
    assert not paying(gate)
    chances = [gate.allow() for _ in range(20)]
    assert chances.count(True) == 2 and chances[9] and chances[19]
    gate.record(True)  # the probe caught
    assert paying(gate) and all(gate.allow() for _ in range(5))


def test_a_poller_whose_polls_miss_stops_spinning(
    pair: tuple[socket.socket, socket.socket],
) -> None:
    """After 20 polls that all ran out (nothing came), most calls return False at once without
    reading the clock (skipped), so a stream that never fits the window costs no CPU."""
    rx, _ = pair
    clock = ScriptedClock()
    poller = SocketPoller(rx, clock=clock)
    for _ in range(20):
        assert poller.poll(clock.t + 0.002, lambda d, a: True) is False
    reads = clock.reads
    results = [poller.poll(clock.t + 0.002, lambda d, a: True) for _ in range(9)]
    assert results == [False] * 9 and clock.reads == reads  # skipped, no spin
    assert poller.stats.skipped == 9 and poller.stats.polls == 20
