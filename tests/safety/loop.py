"""A MasCore and an RcsCore over the real link, in a small virtual-time loop, on a fake terrain
model that behaves like the real one on a straight track (samples move closer as the robot
drives; a no-go stretch starts at ``hazard_x_m``)."""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field
from typing import Any

from mas.config import MasConfig
from mas.core import MasCore, SensorInputs
from protocol.messages import Telemetry
from rcs.config import RcsConfig
from rcs.core import RcsCore
from rcs.supervisor import Intent
from vehicle.prediction import SampleFlag, TerrainPrediction, TerrainSample, TerrainStatus

MAS_ADDR = ("10.0.0.1", 47800)
RCS_ADDR = ("10.0.0.2", 40000)
PSK = bytes(range(32))
REACH_M = 1.3
T_S, DT_M = 0.1, 0.02


class TrackTerrain:
    """Stands in for FullTerrainModel: level ground up to ``hazard_x_m``, beyond it terrain at
    ``hazard_roll_rad`` (a side slope), sensed up to REACH_M ahead. Its odometry is perfect
    (``position`` gives the true x), so the tests see the envelope's errors alone."""

    def __init__(self, hazard_x_m: float, hazard_roll_rad: float, position: Any) -> None:
        self.hazard_x_m = hazard_x_m
        self.hazard_roll_rad = hazard_roll_rad
        self.position = position

    def update(
        self,
        now: float,
        points: Any,
        v: float,
        w: float,
        roll: float,
        pitch: float,
        **_: Any,
    ) -> TerrainPrediction:
        x = self.position()
        samples = [TerrainSample(0.0, roll, pitch, SampleFlag.CURRENT)]
        for ahead in (0.2, 0.4, 0.6, 0.8, 1.0, 1.2):
            if x + ahead >= self.hazard_x_m:  # reported where it begins, as a good model does
                samples.append(
                    TerrainSample(max(0.0, self.hazard_x_m - x), self.hazard_roll_rad, 0.0)
                )
                break
            samples.append(TerrainSample(ahead, 0.0, 0.0))
        return TerrainPrediction(TerrainStatus.OK, tuple(samples), REACH_M, REACH_M, 0.5)


@dataclass
class Loop:
    mode: str = "none"
    envelope: bool = True
    hazard_x_m: float = 2.0
    hazard_roll_rad: float = math.radians(30.0)
    attitude: tuple[float, float] = (0.0, 0.0)  # what the inclinometer reads
    mas_cfg: MasConfig = field(default_factory=MasConfig)
    t: float = 0.0
    v_mps: float = 0.0  # the tracks follow the motor output (ideal motors)
    x_m: float = 0.0
    outputs: list[tuple[float, float, float]] = field(default_factory=list)  # (t, v, omega)
    packets: list[Telemetry] = field(default_factory=list)  # terrain packets the RCS received

    def __post_init__(self) -> None:
        rng = random.Random(1)
        self.mas = MasCore(self.mas_cfg, PSK, random_bytes=rng.randbytes, envelope=self.envelope)
        self.terrain = TrackTerrain(self.hazard_x_m, self.hazard_roll_rad, lambda: self.x_m)
        self.mas.full = self.terrain  # type: ignore[assignment]
        self.rcs = RcsCore(
            RcsConfig(), PSK, MAS_ADDR, mode=self.mode, random_bytes=rng.randbytes, start_armed=True
        )
        self.rcs.connect(0.0)

    def _exchange(self, now: float) -> None:
        for _ in range(10):  # until both sides are quiet (handshakes, replies)
            moved = False
            for data, _addr in self.rcs.link.datagrams_to_send(now):
                self.mas.receive_datagram(data, RCS_ADDR, now)
                moved = True
            for data, _addr in self.mas.link.datagrams_to_send(now):
                self.rcs.receive_datagram(data, MAS_ADDR, now)
                if self.rcs.latest is not None and (
                    not self.packets or self.packets[-1] is not self.rcs.latest.telemetry
                ):
                    self.packets.append(self.rcs.latest.telemetry)
                moved = True
            if not moved:
                return

    def run(self, seconds: float, v_mps: float, omega_rad_s: float = 0.0) -> None:
        """Drive with the operator asking for (v, omega) for ``seconds``."""
        self.rcs.set_intent(Intent(v_mps, omega_rad_s))
        end = self.t + seconds
        k = round(self.t / DT_M)
        while self.t < end - 1e-9:
            now = self.t
            if k % round(T_S / DT_M) == 0:
                self.mas.sense(
                    now,
                    SensorInputs(attitude=self.attitude, v_mps=self.v_mps, frame_t_s=now),
                )
                self.mas.publish(now)
            self.mas.handle_timer(now)
            self.rcs.handle_timer(now)
            self._exchange(now)
            v, w = self.mas.motor_output(now, DT_M)
            self.outputs.append((now, v, w))
            self.x_m += v * DT_M
            self.v_mps = v
            k += 1
            self.t = k * DT_M
