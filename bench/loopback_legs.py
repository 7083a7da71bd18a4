"""Where the loopback round trip goes, leg by leg: one ``bench.loopback`` session with both
daemons' leg traces on (protocol.legtrace), joined per terrain packet on one clock.

    python -m bench.loopback_legs --cycles 1500 [--realtime]

Legs of each answered terrain packet (all on time.monotonic, ms; p50 / p90 / p99 / max):

- ``mas_build``: the MAS builds the packet (``core.publish``: Telemetry, encode, HMAC);
- ``mas_deliver``: the MAS's ``sendto`` until the RCS socket's kernel timestamp (on loopback
  the kernel queues the datagram at the receiver inside ``sendto``, which returns a few tens of
  us later);
- ``rcs_wakeup``: RCS kernel arrival -> its ``datagram_received`` (its event loop was busy,
  or asleep in epoll);
- ``rcs_decide``: verify + decode, operator intent, supervisor step, the decision hooks and
  the command's encode (the core call);
- ``rcs_deliver``: from there to the MAS socket's kernel timestamp (the hooks that still run
  before the send, ``sendto``);
- ``mas_wakeup``: MAS kernel arrival -> its ``datagram_received`` (what else the MAS loop was
  doing: the rest of its cycle, the motor exchange, the world, the emulators);
- ``rtt``: the benchmark's figure (``response_ms``); ``stamp_to_answer``: from the time the
  packet was stamped before encoding (the legs above add up to it) and ``sendto_to_answer``:
  from the MAS's ``sendto`` returning; ``rtt`` equals one of the two.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import tempfile
from pathlib import Path
from typing import Any

from bench import loopback
from protocol.keys import generate_key_file
from protocol.legtrace import ENV

LEGS = (
    "mas_build",
    "mas_deliver",
    "rcs_wakeup",
    "rcs_decide",
    "rcs_deliver",
    "mas_wakeup",
    "rtt",
    "stamp_to_answer",
    "sendto_to_answer",
)


def _pct(xs: list[float], q: float) -> float:
    s = sorted(xs)
    return s[min(len(s) - 1, max(0, round(q * (len(s) - 1))))]


def join(mas: list[list[Any]], rcs: list[list[Any]]) -> dict[str, list[float]]:
    """Per answered packet, each leg in ms (rows as protocol.legtrace writes them)."""
    tx = {r[1]: r[2:] for r in mas if r[0] == "mas_tx"}  # woke, stamped, built, sent
    by_ref: dict[float, int] = {}
    for c, v in tx.items():  # the answer's response time counts from one of these
        by_ref[round(v[1], 6)] = c
        by_ref[round(v[3], 6)] = c
    rrx = {r[1]: r[2:] for r in rcs if r[0] == "rcs_rx"}  # stamp, kernel, rx, called, sent
    legs: dict[str, list[float]] = {k: [] for k in LEGS}
    for r in mas:
        if r[0] != "mas_rx":
            continue
        m_kernel, m_rx, rtt_ms = r[2], r[3], r[4]
        c = by_ref.get(round(m_rx - rtt_ms / 1e3, 6))
        if c is None or c not in rrx:
            continue
        _woke, stamped, built, sent = tx[c]
        _stamp, r_kernel, r_rx, r_called, _r_sent = rrx[c]
        if None in (m_kernel, r_kernel, r_called):
            continue
        for k, v in (
            ("mas_build", built - stamped),
            ("mas_deliver", r_kernel - built),
            ("rcs_wakeup", r_rx - r_kernel),
            ("rcs_decide", r_called - r_rx),
            ("rcs_deliver", m_kernel - r_called),
            ("mas_wakeup", m_rx - m_kernel),
            ("rtt", rtt_ms / 1e3),
            ("stamp_to_answer", m_rx - stamped),
            ("sendto_to_answer", m_rx - sent),
        ):
            legs[k].append(v * 1e3)
    return legs


def summarize(legs: dict[str, list[float]]) -> dict[str, Any]:
    out: dict[str, Any] = {"packets": len(legs["rtt"])}
    for k, xs in legs.items():
        if xs:
            out[k] = {
                "p50": round(_pct(xs, 0.5), 3),
                "p90": round(_pct(xs, 0.9), 3),
                "p99": round(_pct(xs, 0.99), 3),
                "max": round(max(xs), 3),
            }
    return out


async def _traced(cycles: int, rt_priority: int, busy_poll_s: float | None) -> dict[str, Any]:
    with tempfile.TemporaryDirectory(prefix="bench-legs-") as tmp:
        d = Path(tmp)
        key = generate_key_file(d / "link.key")
        prefix = d / "legs"
        os.environ[ENV] = str(prefix)
        try:
            session = await loopback.run_session(
                d, key, cycles, 0, rt_priority, busy_poll_s=busy_poll_s
            )
        finally:
            del os.environ[ENV]
        mas = json.loads(Path(f"{prefix}.mas.json").read_text())["rows"]
        rcs = json.loads(Path(f"{prefix}.rcs.json").read_text())["rows"]
    out = summarize(join(mas, rcs))
    out["session"] = {
        k: session[k]
        for k in (
            "cycles",
            "rtt_ms_p50",
            "rtt_ms_p99",
            "lateness_ms_p99",
            "compute_ms_p50",
            "compute_ms_p99",
            "load_avg_before",
            "load_avg_after",
            "steal_pct",
            "cpu_pressure_pct",
            "rt_priority",
            "ta_ms_p99",
            "deadline_misses",
            "loop_stalls",
            "local_faults",
            "distance_m",
            "mas_busy_poll",
            "rcs_busy_poll",
        )
    }
    return out


def run(
    cycles: int = 1500, rt_priority: int = 0, busy_poll_s: float | None = None
) -> dict[str, Any]:
    return asyncio.run(_traced(cycles, rt_priority, busy_poll_s))


if __name__ == "__main__":
    ap = argparse.ArgumentParser(prog="python -m bench.loopback_legs", description=__doc__)
    ap.add_argument("--cycles", type=int, default=1500)
    ap.add_argument("--realtime", action="store_true", help="both daemons at SCHED_FIFO")
    ap.add_argument("--busy-poll-s", type=float, help="both daemons' [link] busy_poll_s (0 = off)")
    a = ap.parse_args()
    rt = loopback.RT_PRIORITY if a.realtime else 0
    print(json.dumps(run(a.cycles, rt, a.busy_poll_s), indent=1))
