"""A small fake MAS for the RCS daemon's tests: the real link (server role, real UDP), the real
command gate and a_c ramp, and a flat-ground "sim" that integrates the motor output.

It speaks the same CLI contract as ``mas run --sim`` as far as the RCS uses it (``--listen``,
``--key``, ``--report``, ``--max-duration-s``; the rest is accepted and ignored), prints
``MAS_LISTENING HOST:PORT`` when ready and writes a report on exit (SIGTERM included). Extra
test knobs: ``--die-after-s`` (exit 3 without a report, as a crash), ``--ignore-sigterm``,
``--turnover-after-s`` (end the run by itself with a turnover in the report), ``--pid-file``,
``--delay-ready-s`` (a slow start).

    python -m tests.daemon_rcs.fake_mas run --sim X --listen 127.0.0.1:0 --key K --report R
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import math
import os
import signal
import sys
from dataclasses import dataclass, field
from typing import Any

from common.files import atomic_write_json, atomic_write_text
from mas.command_gate import CommandGate, GateCommand, Latch
from mas.motors.kinematics import TwistLimiter
from protocol.events import Connected, ConnectionLost, MessageReceived
from protocol.keys import load_key
from protocol.link import LinkConfig
from protocol.messages import Command, CommandFlag, Envelope, FaultFlag, Telemetry
from protocol.udp import LinkEndpoint, open_server
from vehicle.prediction import SampleFlag, TerrainPrediction, TerrainSample, TerrainStatus

FLAT = TerrainPrediction(
    TerrainStatus.OK,
    (
        TerrainSample(0.0, 0.0, 0.0, SampleFlag.CURRENT),
        TerrainSample(0.4, 0.0, 0.0),
        TerrainSample(0.68, 0.0, 0.0),
        TerrainSample(1.2, 0.0, 0.0),
    ),
    unknown_distance_m=3.0,
    sensed_distance_m=3.0,
)


@dataclass
class FakeMasState:
    t0: float = 0.0
    x_m: float = 0.0
    y_m: float = 0.0
    yaw_rad: float = 0.0
    v_mps: float = 0.0
    omega_rad_s: float = 0.0
    distance_m: float = 0.0
    cycles: int = 0
    max_seq_applied: int = 0
    out_of_order_applied: int = 0  # must stay 0: commands applied with a lower seq than before
    supervisor: str | None = None
    moved_while_latched: int = 0
    watchdog_latency_ms: list[float] = field(default_factory=list)
    envelope_reason: int = 0  # telemetry reports an envelope intervention while nonzero
    pitch_rad: float = 0.0


class FakeMas:
    """The fake MAS in-process (tests drive it) or behind :func:`main` (as a child process)."""

    def __init__(
        self, psk: bytes, *, cycle_s: float = 0.1, motor_s: float = 0.02, timeout_s: float = 0.25
    ) -> None:
        self.psk = psk
        self.cycle_s = cycle_s
        self.motor_s = motor_s
        self.gate = CommandGate(timeout_s)
        self.limiter = TwistLimiter(1.5, 1.5)
        self.state = FakeMasState()
        self.ep: LinkEndpoint | None = None
        self.terrain = FLAT
        self.faults_extra = FaultFlag.NONE
        self._tasks: list[asyncio.Task[None]] = []
        self._trip_from: float | None = None

    async def start(self, listen: tuple[str, int] = ("127.0.0.1", 0)) -> tuple[str, int]:
        loop = asyncio.get_running_loop()
        self.state.t0 = loop.time()
        self.ep = await open_server(
            self.psk, listen, LinkConfig.for_cycle(self.cycle_s), on_event=self._on_event
        )
        self._tasks = [
            asyncio.ensure_future(self._cycles()),
            asyncio.ensure_future(self._motors()),
        ]
        host, port = self.ep.local_address[:2]
        return str(host), int(port)

    def close(self) -> None:
        for t in self._tasks:
            t.cancel()
        if self.ep is not None:
            self.ep.close()

    def _on_event(self, ev: object) -> None:
        now = asyncio.get_running_loop().time()
        if isinstance(ev, Connected):
            self.gate.new_session()
        elif isinstance(ev, ConnectionLost):
            self.gate.link_lost(now)
        elif isinstance(ev, MessageReceived) and ev.newest and isinstance(ev.message, Command):
            cmd = ev.message
            self.state.supervisor = cmd.supervisor.label
            f = cmd.flags
            if ev.seq < self.state.max_seq_applied:
                self.state.out_of_order_applied += 1
            accepted = self.gate.offer(
                GateCommand(
                    cmd.v_mps,
                    cmd.omega_rad_s,
                    deadman=bool(f & CommandFlag.DEADMAN),
                    estop=bool(f & CommandFlag.ESTOP),
                    reenable=bool(f & CommandFlag.REENABLE),
                ),
                ev.seq,
                now,
            )
            if accepted:
                self.state.max_seq_applied = max(self.state.max_seq_applied, ev.seq)

    def faults(self) -> FaultFlag:
        f = self.faults_extra
        latch = self.gate.latch
        if latch in (Latch.WATCHDOG, Latch.LINK):
            f |= FaultFlag.WATCHDOG_STOP_LATCHED
        elif latch is Latch.ESTOP:
            f |= FaultFlag.ESTOP_LATCHED
        elif latch is Latch.NOT_ENABLED:
            f |= FaultFlag.NOT_ENABLED
        if self.state.envelope_reason:
            f |= FaultFlag.ENVELOPE_ACTIVE
        return f

    async def _cycles(self) -> None:
        loop = asyncio.get_running_loop()
        k = 0
        while True:
            k += 1
            await asyncio.sleep(max(0.0, self.state.t0 + k * self.cycle_s - loop.time()))
            now = loop.time()
            st = self.state
            st.cycles += 1
            assert self.ep is not None
            env = (
                Envelope(st.envelope_reason, min(st.v_mps, 0.1), 0.0)
                if st.envelope_reason
                else Envelope()
            )
            self.ep.send(
                Telemetry(
                    cycle=st.cycles,
                    mas_time_s=now,
                    v_mps=st.v_mps,
                    omega_rad_s=st.omega_rad_s,
                    pitch_rad=st.pitch_rad,
                    faults=self.faults(),
                    ta_ms=3.0,
                    cg_height_m=0.7,
                    terrain=self.terrain,
                    envelope=env,
                )
            )

    async def _motors(self) -> None:
        loop = asyncio.get_running_loop()
        while True:
            await asyncio.sleep(self.motor_s)
            now = loop.time()
            trips = self.gate.watchdog_trips
            out = self.gate.output(now)
            if self.gate.watchdog_trips != trips and self.gate.last_accepted_t is not None:
                self._trip_from = self.gate.last_accepted_t
            v, w = self.limiter.step(
                out.v_mps, out.omega_rad_s, self.motor_s, 1.5 if out.stopping else None
            )
            st = self.state
            if self._trip_from is not None and abs(v) < abs(st.v_mps):
                st.watchdog_latency_ms.append(1e3 * (now - self._trip_from))
                self._trip_from = None
            st.v_mps, st.omega_rad_s = v, w
            st.yaw_rad += w * self.motor_s
            st.x_m += v * math.cos(st.yaw_rad) * self.motor_s
            st.y_m += v * math.sin(st.yaw_rad) * self.motor_s
            st.distance_m += abs(v) * self.motor_s

    def report(self, end_reason: str, scenario: str = "fake") -> dict[str, Any]:
        st = self.state
        loop_t = asyncio.get_event_loop().time()
        assert self.ep is not None
        link = self.ep.stats().report()
        lat = st.watchdog_latency_ms
        return {
            "scenario": scenario,
            "supervisor": st.supervisor,
            "duration_s": round(loop_t - st.t0, 3),
            "cycles": st.cycles,
            "turnover": end_reason == "turnover",
            "turnover_t_s": round(loop_t - st.t0, 3) if end_reason == "turnover" else None,
            "turnover_kind": "roll_right" if end_reason == "turnover" else None,
            "min_margin": 0.5,
            "min_margin_t_s": 0.0,
            "restricted_s": None,
            "stopped_s": None,
            "distance_m": round(st.distance_m, 4),
            "final_pose": [round(st.x_m, 4), round(st.y_m, 4), round(math.degrees(st.yaw_rad), 2)],
            "end_reason": end_reason,
            "commands_accepted": self.gate.accepted,
            "packets_rejected": link["packets_rejected"],
            "watchdog_trips": self.gate.watchdog_trips,
            "watchdog_latency_ms_max": max(lat) if lat else None,
            "watchdog_latency_ms": lat,
            "ta_ms_p99": 3.0,
            "lateness_ms_p99": 0.5,
            "deadline_misses": 0,
            "envelope_interventions": 0,
            "envelope_active_s": 0.0,
            "out_of_order_applied": st.out_of_order_applied,
            "fake": True,
        }


def _parse(argv: list[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="fake_mas")
    p.add_argument("command", choices=["run"])
    p.add_argument("--sim", required=True)
    p.add_argument("--listen", default="127.0.0.1:0")
    p.add_argument("--key", required=True)
    p.add_argument("--report")
    p.add_argument("--max-duration-s", type=float)
    p.add_argument("--log-format")
    p.add_argument("--record")
    p.add_argument("--unsafe", action="store_true")
    p.add_argument("--die-after-s", type=float)
    p.add_argument("--ignore-sigterm", action="store_true")
    p.add_argument("--turnover-after-s", type=float)
    p.add_argument("--pid-file")
    p.add_argument("--delay-ready-s", type=float, default=0.0)
    return p.parse_args(argv)


async def _amain(args: argparse.Namespace) -> int:
    host, port_s = args.listen.rsplit(":", 1)
    mas = FakeMas(load_key(args.key))
    addr = await mas.start((host, int(port_s)))
    if args.pid_file:
        atomic_write_text(args.pid_file, str(os.getpid()))
    await asyncio.sleep(args.delay_ready_s)  # a slow start (tests: Ctrl-C while it starts)
    print(f"MAS_LISTENING {addr[0]}:{addr[1]}", flush=True)
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    if args.ignore_sigterm:
        loop.add_signal_handler(signal.SIGTERM, lambda: None)
    else:
        loop.add_signal_handler(signal.SIGTERM, stop.set)
    loop.add_signal_handler(signal.SIGINT, stop.set)
    limits = [
        (t, why)
        for t, why in (
            (args.die_after_s, "die"),
            (args.turnover_after_s, "turnover"),
            (args.max_duration_s, "interrupted"),
        )
        if t is not None
    ]
    end = "interrupted"
    timeout = min((t for t, _ in limits), default=None)
    with contextlib.suppress(TimeoutError):
        await asyncio.wait_for(stop.wait(), timeout)
        timeout = None
    if timeout is not None:
        end = next(why for t, why in limits if t == timeout)
    if end == "die":
        os._exit(3)
    if args.report:
        atomic_write_json(args.report, mas.report(end, scenario=os.path.basename(args.sim)))
    mas.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parse(sys.argv[1:] if argv is None else argv)
    return asyncio.run(_amain(args))


if __name__ == "__main__":
    sys.exit(main())
