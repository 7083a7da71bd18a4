"""Shared pieces of the RCS daemon tests: an in-memory MAS link for the core, decisions."""

from __future__ import annotations

import math

from protocol.config import LinkConfig
from protocol.events import Address
from protocol.link import Link
from protocol.messages import FaultFlag, Telemetry
from rcs.config import RcsConfig
from rcs.core import RcsCore
from rcs.supervisor import Decision, Intent, Measured, Mode, Supervisor
from tests.daemon_rcs.fake_mas import FLAT
from vehicle import VehicleParams
from vehicle.prediction import TerrainPrediction, TerrainSample, TerrainStatus

PSK = bytes(range(32))
MAS: Address = ("10.0.0.1", 47800)
RCS: Address = ("10.0.0.2", 40000)


class MemoryMas:
    """A server Link joined to an RcsCore in memory: handshake, then telemetry on demand."""

    def __init__(self, core: RcsCore) -> None:
        self.core = core
        self.link = Link.server(PSK, LinkConfig.for_cycle(0.1))
        self.cycle = 0
        self.t = 0.0
        core.connect(self.t)
        self.exchange()

    def exchange(self) -> None:
        for _ in range(6):
            for data, _ in self.core.link.datagrams_to_send(self.t):
                self.link.receive_datagram(data, RCS, self.t)
            for data, _ in self.link.datagrams_to_send(self.t):
                self.core.receive_datagram(data, MAS, self.t)
            while self.link.next_event() is not None:
                pass

    def packet(
        self,
        dt: float = 0.1,
        *,
        terrain: TerrainPrediction = FLAT,
        faults: FaultFlag = FaultFlag.NONE,
        ta_ms: float = 3.0,
        v_mps: float = 0.0,
        **kw: object,
    ) -> Telemetry:
        self.t += dt
        self.core.handle_timer(self.t)
        self.cycle += 1
        msg = Telemetry(
            cycle=self.cycle,
            mas_time_s=self.t,
            v_mps=v_mps,
            faults=faults,
            ta_ms=ta_ms,
            cg_height_m=0.7,
            terrain=terrain,
            **kw,  # type: ignore[arg-type]
        )
        self.link.send(msg, self.t)
        self.exchange()
        return msg


def core(mode: str = "full", armed: bool = True) -> RcsCore:
    return RcsCore(RcsConfig(), PSK, MAS, mode=mode, start_armed=armed)


def side_slope_decision(t: float = 0.1) -> Decision:
    """A restricted decision (a 14 deg side slope ahead while turning)."""
    side = TerrainPrediction(
        TerrainStatus.OK, (TerrainSample(0.3, math.radians(14), 0.0),), unknown_distance_m=3.0
    )
    return Supervisor(Mode.FULL, VehicleParams()).step(
        t, Intent(0.5, math.radians(60)), side, Measured(v_mps=0.5)
    )
