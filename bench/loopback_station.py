"""A scripted operator station process for the loopback benchmark: the real ``RcsCore``.

    python -m bench.loopback_station --config RCS.toml --peer HOST:PORT --key FILE \\
        --script SCENARIO.toml [--duration-s S] [--report OUT.json]

It is the RCS side of ``bench.loopback`` until ``rcs run --headless --script`` (the RCS daemon)
is merged, and takes the same options: the real RcsCore (supervisor, command stream every
T_s/2, a command sent at once in answer to every new terrain packet) on a UDP socket to the
MAS, the scenario's ``[[operator]]`` steps from the moment the link is up (armed, as a scripted
operator is), for the scenario's duration. Then the hands come off (zero, no deadman) for two
command periods and it exits. Nothing here is timed by the station itself except the
supervisor's own step (``decide_us``), for the report.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import sys
import time
from pathlib import Path
from typing import Any, cast

from common.config import load_config
from common.netaddr import parse_hostport
from protocol.events import Address
from protocol.keys import load_key
from rcs.config import RcsConfig
from rcs.core import RcsCore
from rcs.input.script import ScriptedOperator
from rcs.supervisor import Intent
from sim.scenario import load_scenario


class StationEndpoint(asyncio.DatagramProtocol):
    """RcsCore on a connected UDP socket: datagrams in, the link's datagrams out, one timer."""

    def __init__(self, core: RcsCore, operator: ScriptedOperator) -> None:
        self.core = core
        self.operator = operator
        self.t0: float | None = None  # the script's start: the link's first establishment
        self.hands_off = False
        self._transport: asyncio.DatagramTransport | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._timer: asyncio.TimerHandle | None = None
        self._timer_at: float | None = None
        self.decide_ns: list[int] = []
        self.down_ms: list[float] = []

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self._transport = cast(asyncio.DatagramTransport, transport)
        self._loop = asyncio.get_running_loop()

    def datagram_received(self, data: bytes, addr: Address) -> None:
        now = self._now()
        self._intent(now)
        t = time.perf_counter_ns()
        before = self.core.latest
        self.core.receive_datagram(data, addr, now)
        self.decide_ns.append(time.perf_counter_ns() - t)
        self.flush(now)
        rx = self.core.latest
        if rx is not None and rx is not before:
            # both processes read CLOCK_MONOTONIC: the packet's own send time gives the one-way delay
            self.down_ms.append((now - rx.telemetry.mas_time_s) * 1e3)

    def error_received(self, exc: Exception) -> None:  # the MAS not up yet, or gone
        pass

    def _now(self) -> float:
        assert self._loop is not None
        return self._loop.time()

    def _intent(self, now: float) -> None:
        if self.t0 is None and self.core.link_ok:
            self.t0 = now
        if self.hands_off or self.t0 is None:
            self.core.set_intent(Intent(0.0, 0.0, deadman=not self.hands_off))
        else:
            self.core.set_intent(self.operator.intent(now - self.t0))

    def start(self) -> None:
        now = self._now()
        self._intent(now)
        self.core.connect(now)
        self.flush(now)

    def flush(self, now: float) -> None:
        if self._transport is None:
            return
        for data, _addr in self.core.link.datagrams_to_send(now):
            self._transport.sendto(data)
        when = self.core.get_timer()
        if when != self._timer_at:
            if self._timer is not None:
                self._timer.cancel()
            self._timer = self._loop.call_at(when, self._on_timer) if when and self._loop else None
            self._timer_at = when

    def _on_timer(self) -> None:
        self._timer = None
        self._timer_at = None
        now = self._now()
        self._intent(now)
        self.core.handle_timer(now)
        self.flush(now)

    def close(self) -> None:
        if self._timer is not None:
            self._timer.cancel()
        if self._transport is not None:
            self._transport.close()


async def run_station(
    cfg: RcsConfig, psk: bytes, peer: Address, operator: ScriptedOperator, duration_s: float
) -> dict[str, Any]:
    loop = asyncio.get_running_loop()
    core = RcsCore(cfg, psk, peer, start_armed=True)
    ep = StationEndpoint(core, operator)
    await loop.create_datagram_endpoint(lambda: ep, remote_addr=peer)
    ep.start()
    connect_deadline = loop.time() + 30.0
    while ep.t0 is None:
        if loop.time() > connect_deadline:
            ep.close()
            raise TimeoutError("the MAS did not answer within 30 s")
        await asyncio.sleep(0.01)
    await asyncio.sleep(max(0.0, ep.t0 + duration_s - loop.time()))
    ep.hands_off = True
    await asyncio.sleep(2 * core.command_period_s + 0.05)
    ep.close()
    st = core.link.stats()
    decide = sorted(ep.decide_ns)
    down = sorted(ep.down_ms)
    return {
        "decisions": core.stats.decisions,
        "commands_sent": core.stats.commands_sent,
        "telemetry_received": core.stats.telemetry_received,
        "link_losses": core.stats.link_losses,
        "link": st.report(),
        "receive_us_p50": round(decide[len(decide) // 2] / 1e3, 1) if decide else None,
        "down_ms_p50": round(down[len(down) // 2], 3) if down else None,
        "down_ms_p99": round(down[int(0.99 * (len(down) - 1))], 3) if down else None,
        "receive_us_p99": round(decide[int(0.99 * (len(decide) - 1))] / 1e3, 1) if decide else None,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench.loopback_station", description=__doc__)
    ap.add_argument("--config", help="RCS config (TOML)")
    ap.add_argument("--peer", required=True, help="the MAS's HOST:PORT")
    ap.add_argument("--key", required=True, help="the link key file")
    ap.add_argument("--script", required=True, help="a scenario whose [[operator]] steps drive")
    ap.add_argument("--duration-s", type=float, help="default: the scenario's duration")
    ap.add_argument("--report", help="write the station's JSON report here")
    args = ap.parse_args(argv)
    cfg = load_config(RcsConfig, args.config) if args.config else RcsConfig()
    scenario = load_scenario(args.script)
    operator = ScriptedOperator(scenario.operator)
    duration = args.duration_s if args.duration_s is not None else scenario.duration_s
    peer = parse_hostport(args.peer, what="--peer")
    try:
        out = asyncio.run(run_station(cfg, load_key(args.key), peer, operator, duration))
    except TimeoutError as e:
        print(f"loopback_station: error: {e}", file=sys.stderr)
        return 1
    if args.report:
        Path(args.report).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
