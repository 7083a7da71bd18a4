"""Floods of forged, malformed, oversize and replayed datagrams at the MAS's port, end to end."""

import asyncio
import random
import signal
import socket
import time

import pytest

from protocol.faultproxy import FaultProxy
from protocol.faults import FaultModel
from tests.e2e.procs import DATA, truth_speeds

pytestmark = pytest.mark.e2e


class Capture(FaultModel):
    """A fault-free direction that keeps a copy of every datagram (for the replays)."""

    def __init__(self) -> None:
        super().__init__()
        self.seen: list[bytes] = []

    def process(self, data: bytes, now: float) -> list[tuple[float, bytes]]:
        self.seen.append(bytes(data))
        return super().process(data, now)


def flood(port: int, datagrams: list[bytes]) -> None:
    """Send them paced (10 per 5 ms), so the kernel's receive buffer rarely overflows."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for i, d in enumerate(datagrams):
            s.sendto(d, ("127.0.0.1", port))
            if i % 10 == 9:
                time.sleep(0.005)
    finally:
        s.close()


def udp_drops(port: int) -> int:
    """Datagrams the kernel dropped at the socket bound to 127.0.0.1:port (receive buffer full:
    the MAS never saw them), from /proc/net/udp's drops column."""
    want = f"0100007F:{port:04X}"
    with open("/proc/net/udp") as f:
        for line in f.readlines()[1:]:
            cols = line.split()
            if cols[1] == want:
                return int(cols[-1])
    return 0


def garbage(captured: list[bytes], rng: random.Random) -> list[bytes]:
    forged = [rng.randbytes(rng.randint(0, 200)) for _ in range(800)]
    malformed = []
    for _ in range(800):
        d = bytearray(rng.choice(captured))
        for _ in range(rng.randint(1, 4)):
            d[rng.randrange(len(d))] ^= 1 << rng.randrange(8)
        malformed.append(bytes(d[: rng.randint(1, len(d))]) if rng.random() < 0.3 else bytes(d))
    oversize = [rng.randbytes(rng.randint(201, 1400)) for _ in range(100)]
    return forged + malformed + oversize


async def test_floods_are_rejected_nothing_moves_and_the_mas_stays_up(procs, key):
    """After a real session, replays of all its datagrams plus forged, malformed and oversize
    ones: all rejected and counted, no command applied, the robot stays still, and a new
    operator session still works."""
    mas = procs.mas(DATA / "flat-long.toml", key, record=True)
    assert mas.port is not None
    c2s = Capture()
    proxy = FaultProxy(("127.0.0.1", mas.port), c2s, FaultModel())
    addr = await proxy.start(("127.0.0.1", 0))
    rcs = procs.rcs_run(DATA / "flat-long.toml", addr[1], key)
    await asyncio.to_thread(rcs.wait_started)
    await asyncio.sleep(1.5)
    rcs.stop(signal.SIGTERM)  # hands off: zero command, the robot comes to rest
    proxy.close()
    await asyncio.sleep(1.0)
    rng = random.Random(11)
    replays = c2s.seen * 2
    junk = garbage(c2s.seen, rng)
    t0 = time.monotonic()
    flood(mas.port, replays + junk)
    await asyncio.sleep(0.5)
    flood(mas.port, replays)  # again, after the old session is lost
    await asyncio.sleep(1.2)
    t1 = time.monotonic()
    assert mas.alive()
    drops = udp_drops(mas.port)
    rcs2 = procs.rcs_run(DATA / "rearm-drive.toml", mas.port, key)  # neutral first, then drive
    rcs2.wait_started()
    await asyncio.sleep(2.0)
    rcs2.stop(signal.SIGTERM)
    mas.stop(signal.SIGTERM)
    r = mas.report_json()
    rejected = sum(r["packets_rejected"].values())
    sent = 3 * len(c2s.seen) + len(junk)
    assert rejected + drops >= sent  # every one the MAS saw was rejected (+ its own traffic)
    assert rejected >= 0.5 * sent
    assert {"replay", "bad_tag", "oversize"} <= set(r["packets_rejected"])
    assert r["packets_rejected"].get("internal_error", 0) == 0
    cycles = mas.cycles()
    during = [c for c in cycles if t0 <= c["t_s"] <= t1]
    assert len(during) >= 15
    assert len({c["command"]["seq"] for c in during if c.get("command")}) <= 1  # nothing new
    speeds = truth_speeds(during)
    assert max(v for _, v in speeds) < 0.005  # nothing moved
    after = [v for _, v in truth_speeds([c for c in cycles if c["t_s"] > t1 + 1.0])]
    assert max(after) > 0.3  # the new session drives: the daemon is fine
