"""Protocol benchmark: cost of encode+authenticate and verify+decode, and worst-case sizes.

    python -m bench.protocol_bench          # prints JSON

Each figure is the median over 41 batches of the per-operation mean of a 250-operation batch
(about 10 000 operations), in microseconds, for a full terrain packet (8 samples) and a Command.
``link_send_us`` / ``link_receive_us`` add the link's own work (echo stamping, replay window,
events) to the codec and HMAC. Not a test: figures vary with the machine; compare ratios.
"""

from __future__ import annotations

import json
import math
import platform
import statistics
import sys
import time
from collections.abc import Callable
from typing import Any

from protocol import auth, codec
from protocol.link import Link
from protocol.messages import (
    MESSAGE_TYPES,
    Command,
    CommandFlag,
    Echo,
    Envelope,
    FaultFlag,
    Message,
    Telemetry,
)
from protocol.virtualnet import SERVER_ADDR, VirtualNetwork, drain
from protocol.wiresize import max_sizes
from vehicle.prediction import SampleFlag, TerrainPrediction, TerrainSample, TerrainStatus

BATCHES = 41
BATCH = 250
KEY = bytes(range(32))


def sample_telemetry() -> Telemetry:
    samples = tuple(
        TerrainSample(
            0.1 * i - 0.2, 0.03 * i, -0.02 * i, SampleFlag.CURRENT if i == 2 else SampleFlag.NONE
        )
        for i in range(8)
    )
    return Telemetry(
        cycle=123_456,
        mas_time_s=3600.123456,
        v_mps=0.61,
        omega_rad_s=-0.2,
        roll_rad=0.12,
        pitch_rad=-0.05,
        faults=FaultFlag.NONE,
        ta_ms=41.5,
        cg_height_m=0.7,
        terrain=TerrainPrediction(TerrainStatus.OK, samples, 1.9, 1.6, 0.5),
        envelope=Envelope(0, 0.0, 0.0),
        echo=Echo(987_654, 0.0123),
    )


def sample_command() -> Command:
    return Command(
        0.55, 0.3, flags=CommandFlag.DEADMAN, terrain_cycle=123_456, echo=Echo(5432, 0.004)
    )


def median_us(op: Callable[[], object]) -> float:
    means = []
    for _ in range(BATCHES):
        t0 = time.perf_counter_ns()
        for _ in range(BATCH):
            op()
        means.append((time.perf_counter_ns() - t0) / BATCH / 1000)
    return round(statistics.median(means), 2)


def _codec_costs(msg: Message) -> tuple[float, float]:
    msg_type = MESSAGE_TYPES[type(msg)]
    datagram = codec.encode_datagram(msg, 0x1234_5678, 42, KEY)

    def verify_decode() -> object:
        codec.parse_header(datagram)
        if not auth.verify(KEY, datagram):
            raise AssertionError("tag")
        return codec.decode_body(msg_type, datagram[codec.HEADER_LEN : -auth.TAG_LEN])

    return median_us(lambda: codec.encode_datagram(msg, 0x1234_5678, 42, KEY)), median_us(
        verify_decode
    )


def _link_pair_costs(sender: Link, receiver: Link, msg: Any, now: float) -> tuple[float, float]:
    def send() -> object:
        seq = sender.send(msg, now)
        sender.datagrams_to_send(now)
        return seq

    send_us = median_us(send)
    datagrams: list[bytes] = []
    for _ in range(BATCHES * BATCH):
        sender.send(msg, now)
        datagrams.extend(d for d, _ in sender.datagrams_to_send(now))
    it = iter(datagrams)

    def receive() -> object:
        receiver.receive_datagram(next(it), ("10.0.0.2", 40000), now)
        return receiver.next_event()

    receive_us = median_us(receive)
    assert receiver.stats().rejected_total == 0
    return send_us, receive_us


def _link_costs() -> dict[str, dict[str, float]]:
    net = VirtualNetwork(Link.client(KEY, SERVER_ADDR), Link.server(KEY))
    net.client.connect(0.0)
    net.run_until(0.1)
    drain(net.client)
    drain(net.server)
    out: dict[str, dict[str, float]] = {"link_send_us": {}, "link_receive_us": {}}
    for name, sender, receiver, msg in (
        ("Telemetry", net.server, net.client, sample_telemetry()),
        ("Command", net.client, net.server, sample_command()),
    ):
        send_us, receive_us = _link_pair_costs(sender, receiver, msg, net.now)
        out["link_send_us"][name] = send_us
        out["link_receive_us"][name] = receive_us
    return out


def run() -> dict[str, Any]:
    """The benchmark figures as a JSON-ready dict."""
    tel_enc, tel_dec = _codec_costs(sample_telemetry())
    cmd_enc, cmd_dec = _codec_costs(sample_command())
    result: dict[str, Any] = {
        "encode_auth_us": {"Telemetry": tel_enc, "Command": cmd_enc},
        "verify_decode_us": {"Telemetry": tel_dec, "Command": cmd_dec},
        "max_sizes": max_sizes(),
        "max_datagram": codec.MAX_DATAGRAM,
        "sizes_8_samples": {
            "Telemetry": len(codec.encode_datagram(sample_telemetry(), 0x1234_5678, 42, KEY)),
            "Command": len(codec.encode_datagram(sample_command(), 0x1234_5678, 42, KEY)),
        },
        "method": f"median of {BATCHES} batch means, {BATCH} operations per batch",
        "python": platform.python_version(),
    }
    result.update(_link_costs())
    assert all(
        math.isfinite(v) for d in ("encode_auth_us", "verify_decode_us") for v in result[d].values()
    )
    return result


if __name__ == "__main__":
    json.dump(run(), sys.stdout, indent=2)
    print()
