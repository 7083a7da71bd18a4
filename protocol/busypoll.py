"""Polling a UDP socket for a moment instead of sleeping in epoll: the low-latency receive.

A daemon that knows a datagram is due within a millisecond or two (the MAS: the command
answering the terrain packet it has just sent; the RCS: the next terrain packet) polls its
socket in a tight loop for that moment (``[link] busy_poll_s``). Waking from epoll costs ~0.1 ms
typically and up to ~1 ms on a shared virtual machine, where the idle vCPU must first be
scheduled again; a poll sees the datagram within microseconds. The price is CPU time: the poll
keeps its core busy until the datagram arrives or its window closes, so windows are short and
bounded, and polling needs a second CPU (on one, the poll would hold off the very process it
waits for on loopback): :func:`can_poll`.

The poller reads the asyncio transport's socket through a duplicate descriptor with
``MSG_DONTWAIT``. A datagram read here never reaches the event loop's reader; the loop finds the
queue empty (asyncio ignores ``BlockingIOError`` on read). This is an adapter: the daemons' cores
stay sans-IO, and ``protocol.arrival`` (when the next datagram is due) is pure.
"""

from __future__ import annotations

import os
import socket
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import structlog

log = structlog.get_logger(__name__)

_MAX_DATAGRAM = 65536
# Handles the datagram; True when it was the one being waited for (the poll then ends).
Handler = Callable[[bytes, Any], bool]


def can_poll() -> bool:
    """Whether this process may run on two CPUs or more (polling on one would starve the peer)."""
    try:
        return len(os.sched_getaffinity(0)) >= 2
    except (AttributeError, OSError):  # no affinity API: count the machine's CPUs
        return (os.cpu_count() or 1) >= 2


@dataclass
class PollStats:
    """What polling cost and caught, for the daemons' reports."""

    polls: int = 0
    hits: int = 0  # the awaited datagram came while polling
    misses: int = 0  # the window closed first
    datagrams: int = 0  # everything received while polling, awaited or not
    errors: int = 0
    # not polled: nothing could come in the window (the MAS: no session yet, the link cut, a
    # round trip longer than the window), or recent polls mostly missed (PollGate)
    skipped: int = 0
    busy_s: float = 0.0  # CPU time spent polling (wall time inside poll())
    window_s: float = 0.0  # the daemon's window ([link] busy_poll_s, at most T_s/4)

    def report(self) -> dict[str, Any]:
        """The figures for a daemon's report."""
        return {
            "window_ms": round(self.window_s * 1e3, 3),
            "polls": self.polls,
            "hits": self.hits,
            "misses": self.misses,
            "datagrams": self.datagrams,
            "errors": self.errors,
            "skipped": self.skipped,
            "busy_ms_per_poll": round(1e3 * self.busy_s / self.polls, 3) if self.polls else 0.0,
        }


class PollGate:
    """Whether the next poll is worth its CPU time, from how the recent ones went (pure).

    While fewer than ``min_share`` of the last ``window`` polls caught their datagram (a jittery
    radio link, a peer slower than the window), only every ``probe_every``-th chance polls; a
    probe that catches its datagram resumes polling every time.
    """

    def __init__(self, window: int = 20, min_share: float = 0.5, probe_every: int = 10) -> None:
        self._recent: deque[bool] = deque(maxlen=window)
        self._min_share = min_share
        self._probe_every = probe_every
        self._chances = 0

    @property
    def paying(self) -> bool:
        """True unless a full window of polls caught less than ``min_share``."""
        recent = self._recent
        return len(recent) < (recent.maxlen or 0) or sum(recent) >= self._min_share * len(recent)

    def allow(self) -> bool:
        """Whether to poll at this chance (counted: every ``probe_every``-th one probes)."""
        if self.paying:
            return True
        self._chances += 1
        if self._chances >= self._probe_every:
            self._chances = 0
            return True
        return False

    def record(self, caught: bool) -> None:
        """The outcome of a poll that ran."""
        if caught and not self.paying:
            self._recent.clear()  # a probe caught: the datagrams fit in the window again
        self._recent.append(caught)


class SocketPoller:
    """Non-blocking reads of one UDP socket in a tight loop, for a bounded window."""

    def __init__(self, sock: socket.socket, *, clock: Callable[[], float] = time.monotonic):
        self._sock = sock
        self._clock = clock
        self.stats = PollStats()
        self.gate = PollGate()

    @classmethod
    def for_transport(cls, transport: Any) -> SocketPoller | None:
        """A poller on an asyncio datagram transport's socket (a duplicate descriptor), or None
        when the transport has no socket (a test double) or it cannot be duplicated."""
        ts = transport.get_extra_info("socket")
        if ts is None:
            return None
        try:
            return cls(socket.socket(fileno=os.dup(ts.fileno())))
        except OSError as e:
            log.warning("busy polling off: cannot duplicate the socket", error=str(e))
            return None

    @classmethod
    def for_window(cls, transport: Any, window_s: float) -> SocketPoller | None:
        """The daemons' poller: on ``transport`` when polling is on (``window_s`` > 0) and can
        pay (:func:`can_poll`), else None."""
        if window_s <= 0.0 or not can_poll():
            return None
        poller = cls.for_transport(transport)
        if poller is not None:
            poller.stats.window_s = window_s
        return poller

    def poll(self, until: float, handle: Handler) -> bool:
        """Hand each datagram to ``handle`` until it returns True (then True), or until the clock
        reaches ``until`` (then False). A socket error (e.g. ICMP unreachable on a connected
        socket) ends the poll: the event loop takes over again. While recent polls mostly
        missed, most calls return False at once (``gate``, counted as ``skipped``)."""
        st = self.stats
        if not self.gate.allow():
            st.skipped += 1
            return False
        st.polls += 1
        start = self._clock()
        caught = False
        try:
            caught = self._spin(until, handle)
            return caught
        finally:
            st.busy_s += self._clock() - start
            self.gate.record(caught)

    def _spin(self, until: float, handle: Handler) -> bool:
        st = self.stats
        recv, clock, flags = self._sock.recvfrom, self._clock, socket.MSG_DONTWAIT
        while True:
            try:
                data, addr = recv(_MAX_DATAGRAM, flags)
            except BlockingIOError:
                if clock() >= until:
                    st.misses += 1
                    return False
                continue
            except OSError as e:
                st.errors += 1
                log.debug("busy poll socket error", error=str(e))
                return False
            st.datagrams += 1
            if handle(data, addr):
                st.hits += 1
                return True
            if clock() >= until:
                st.misses += 1
                return False

    def close(self) -> None:
        self._sock.close()


__all__ = ["Handler", "PollGate", "PollStats", "SocketPoller", "can_poll"]
