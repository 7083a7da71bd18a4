"""Fuzz the link's receive path with random and mutated datagrams.

    python -m bench.fuzz_link --count 100000 [--seed 1] [--json OUT.json]

A real session (virtual network, every message type, full 8-sample telemetry) is recorded first;
its datagrams have all been delivered, so even an exact copy is a replay. Then ``count`` inputs are
fed to the established MAS (server) and RCS (client) links: pure random bytes, random bytes behind
a plausible header, and mutations of the recorded datagrams (bit flips, byte writes, truncation,
extension, splices, header swaps, tag swaps, field rewrites). Each must be rejected, none may raise,
and none may produce an event. Prints the tally by rejection reason.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import sys
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from protocol.codec import HEADER, HEADER_LEN, VERSION
from protocol.link import Link, LinkState
from protocol.messages import (
    Command,
    CommandFlag,
    EStop,
    Telemetry,
)
from protocol.virtualnet import SERVER_ADDR, VirtualNetwork, drain
from protocol.wiresize import largest_message
from vehicle.prediction import SampleFlag, TerrainPrediction, TerrainSample, TerrainStatus

PSK = bytes(range(32))
CLIENT_ADDR = ("10.0.0.2", 40000)


class _Recorder:
    def __init__(self) -> None:
        self.seen: list[bytes] = []

    def process(self, datagram: bytes, now: float) -> list[tuple[float, bytes]]:
        self.seen.append(datagram)
        return [(now, datagram)]


@dataclass
class Corpus:
    net: VirtualNetwork
    to_server: list[bytes]  # recorded client -> server datagrams
    to_client: list[bytes]


def record_session(seed: int) -> Corpus:
    """An established pair and every datagram it exchanged (all already delivered)."""
    rng = random.Random(seed)
    c2s, s2c = _Recorder(), _Recorder()
    net = VirtualNetwork(
        Link.client(PSK, SERVER_ADDR, random_bytes=rng.randbytes),
        Link.server(PSK, random_bytes=rng.randbytes),
        c2s=c2s,
        s2c=s2c,
    )
    net.client.connect(0.0)
    net.run_until(0.2)
    terrain = TerrainPrediction(
        TerrainStatus.OK,
        tuple(TerrainSample(0.1 * i, 0.02 * i, -0.01 * i, SampleFlag.NONE) for i in range(8)),
        2.0,
        1.5,
        0.4,
    )
    t = 0.2

    def traffic(t: float, cycles: int) -> float:
        for k in range(1, cycles + 1):
            t += 0.05
            net.client.send(Command(0.02 * k, 0.01, flags=CommandFlag.DEADMAN, terrain_cycle=k), t)
            if k % 2 == 0:
                net.server.send(Telemetry(cycle=k, mas_time_s=t, terrain=terrain), t)
            if k % 10 == 0:
                net.client.send(EStop(), t)
                net.server.send(EStop(), t)
            net.run_until(t)
        net.server.send(largest_message(Telemetry), t)
        net.client.send(largest_message(Command), t)
        return t

    t = traffic(t, 20)
    net.client.rehandshake(t)  # so the corpus holds two sessions: old keys must fail too
    net.run_until(t + 0.3)
    t = traffic(t + 0.3, 60)  # most of the corpus is in the live session: exercises the tags
    net.run_until(t + 0.1)
    drain(net.client)
    drain(net.server)
    assert net.client.state is LinkState.ESTABLISHED and net.server.state is LinkState.ESTABLISHED
    return Corpus(net, c2s.seen, s2c.seen)


# ----------------------------------------------------------------- generators


def _random_bytes(rng: random.Random, _c: Corpus, _src: list[bytes]) -> bytes:
    return rng.randbytes(rng.choice((0, 1, 13, 29, 30, 31, rng.randrange(0, 260))))


def _plausible_header(rng: random.Random, c: Corpus, _src: list[bytes]) -> bytes:
    session = rng.choice((0, c.net.server.session_id or 1, rng.getrandbits(32)))
    counter = rng.choice((0, 1, rng.getrandbits(16), rng.getrandbits(64)))
    header = HEADER.pack(VERSION, rng.randrange(0, 9), session, counter)
    return header + rng.randbytes(rng.randrange(0, 200 - HEADER_LEN))


def _bit_flips(rng: random.Random, _c: Corpus, src: list[bytes]) -> bytes:
    b = bytearray(rng.choice(src))
    for _ in range(rng.randint(1, 8)):
        i = rng.randrange(len(b) * 8)
        b[i // 8] ^= 1 << (i % 8)
    return bytes(b)


def _byte_writes(rng: random.Random, _c: Corpus, src: list[bytes]) -> bytes:
    b = bytearray(rng.choice(src))
    for _ in range(rng.randint(1, 4)):
        b[rng.randrange(len(b))] = rng.choice((0x00, 0xFF, 0x7F, 0x80, 0xC1, rng.randrange(256)))
    return bytes(b)


def _truncate(rng: random.Random, _c: Corpus, src: list[bytes]) -> bytes:
    d = rng.choice(src)
    return d[: rng.randrange(len(d))] if rng.random() < 0.5 else d[rng.randrange(1, len(d)) :]


def _extend(rng: random.Random, _c: Corpus, src: list[bytes]) -> bytes:
    d = rng.choice(src)
    extra = rng.randbytes(rng.randint(1, 60))
    return d + extra if rng.random() < 0.5 else d[:-16] + extra + d[-16:]


def _splice(rng: random.Random, _c: Corpus, src: list[bytes]) -> bytes:
    a, b = rng.choice(src), rng.choice(src)
    return a[: rng.randrange(len(a) + 1)] + b[rng.randrange(len(b) + 1) :]


def _header_swap(rng: random.Random, _c: Corpus, src: list[bytes]) -> bytes:
    a, b = rng.choice(src), rng.choice(src)
    return a[:HEADER_LEN] + b[HEADER_LEN:]


def _tag_swap(rng: random.Random, _c: Corpus, src: list[bytes]) -> bytes:
    a, b = rng.choice(src), rng.choice(src)
    return a[:-16] + (b[-16:] if rng.random() < 0.5 else rng.randbytes(16))


def _rewrite_header(rng: random.Random, _c: Corpus, src: list[bytes]) -> bytes:
    d = rng.choice(src)
    version, mtype, session, counter = HEADER.unpack_from(d)
    field = rng.randrange(4)
    if field == 0:
        version = rng.choice((0, 2, 255))
    elif field == 1:
        mtype = rng.randrange(256)
    elif field == 2:
        session = rng.getrandbits(32)
    else:
        counter = rng.choice((0, counter + 1, counter + 1000, 2**64 - 1, rng.getrandbits(64)))
    return HEADER.pack(version, mtype, session, counter) + d[HEADER_LEN:]


def _fresh_counter(rng: random.Random, c: Corpus, src: list[bytes]) -> bytes:
    """A live-session datagram moved to an unused counter (and maybe altered): a forgery attempt
    that gets past the replay window, so only the tag can stop it."""
    live = [d for d in src if HEADER.unpack_from(d)[2] == c.net.server.session_id] or src
    d = bytearray(rng.choice(live))
    version, mtype, session, counter = HEADER.unpack_from(d)
    HEADER.pack_into(d, 0, version, mtype, session, counter + 10_000 + rng.getrandbits(20))
    if rng.random() < 0.5:
        i = rng.randrange(HEADER_LEN, len(d))
        d[i] ^= 1 << rng.randrange(8)
    return bytes(d)


def _exact_copy(rng: random.Random, _c: Corpus, src: list[bytes]) -> bytes:
    return rng.choice(src)  # a plain replay


GENERATORS: dict[str, Callable[[random.Random, Corpus, list[bytes]], bytes]] = {
    "random": _random_bytes,
    "plausible_header": _plausible_header,
    "bit_flips": _bit_flips,
    "byte_writes": _byte_writes,
    "truncate": _truncate,
    "extend": _extend,
    "splice": _splice,
    "header_swap": _header_swap,
    "tag_swap": _tag_swap,
    "rewrite_header": _rewrite_header,
    "fresh_counter": _fresh_counter,
    "replay": _exact_copy,
}


def run(count: int = 100_000, seed: int = 1) -> dict[str, Any]:
    """Feed ``count`` fuzz datagrams; return the tally (and whether every one was rejected)."""
    corpus = record_session(seed)
    rng = random.Random(seed)
    server, client = corpus.net.server, corpus.net.client
    now = corpus.net.now
    names = list(GENERATORS)
    by_generator: Counter[str] = Counter()
    exceptions = 0
    events = 0
    start = [server.stats(), client.stats()]
    t0 = time.perf_counter()
    for i in range(count):
        name = names[i % len(names)]
        to_server = rng.random() < 0.5
        src = corpus.to_server if to_server else corpus.to_client
        datagram = GENERATORS[name](rng, corpus, src)
        by_generator[name] += 1
        target = server if to_server else client
        try:
            target.receive_datagram(datagram, CLIENT_ADDR if to_server else SERVER_ADDR, now)
        except Exception:  # the contract: never; counted so the report shows it
            exceptions += 1
        if target.next_event() is not None:
            events += 1
    elapsed = time.perf_counter() - t0
    end = [server.stats(), client.stats()]
    by_reason: Counter[str] = Counter()
    accepted = 0
    for before, after in zip(start, end, strict=True):
        accepted += after.accepted - before.accepted
        for reason, n in after.rejected.items():
            by_reason[reason] += n - before.rejected.get(reason, 0)
    rejected = sum(by_reason.values())
    return {
        "count": count,
        "seed": seed,
        "corpus": {"to_server": len(corpus.to_server), "to_client": len(corpus.to_client)},
        "rejected": rejected,
        "accepted": accepted,
        "events": events,
        "exceptions": exceptions,
        "all_rejected": rejected == count and accepted == 0 and events == 0 and exceptions == 0,
        "by_reason": dict(sorted(by_reason.items(), key=lambda kv: -kv[1])),
        "by_generator": dict(by_generator),
        "us_per_datagram": math.floor(elapsed / max(count, 1) * 1e7) / 10,
        "links_still_established": server.state is LinkState.ESTABLISHED
        and client.state is LinkState.ESTABLISHED,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m bench.fuzz_link", description=__doc__.split("\n")[0]
    )
    parser.add_argument(
        "--count", type=int, default=100_000, help="fuzz datagrams (default 100000)"
    )
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--json", metavar="OUT", help="also write the tally as JSON to OUT")
    args = parser.parse_args(argv)
    if args.count < 1:
        parser.error("--count must be >= 1")
    result = run(args.count, args.seed)
    text = json.dumps(result, indent=2)
    print(text)
    if args.json:
        from common.files import atomic_write_json

        atomic_write_json(args.json, result)
    return 0 if result["all_rejected"] else 1


if __name__ == "__main__":
    sys.exit(main())
