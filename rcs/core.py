"""The RCS core: terrain packets in, the supervisor's command out, forces for the joystick.

Sans-IO like the MAS core: the daemon (real time) and the virtual-time runner feed it datagrams,
the operator's intent and ``now``, and move its datagrams. Commands go out on the core's own
timer every ``command_period_s`` (T_s/2 by default: a command stream, not only replies, so a lost
packet does not starve the MAS watchdog) and, for the lowest latency, right after each new
terrain packet.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from dataclasses import dataclass

from protocol.config import LinkConfig
from protocol.events import Address, Connected, ConnectionLost, MessageReceived
from protocol.link import Link, LinkState
from protocol.messages import Command, CommandFlag, FaultFlag, SupervisorMode, Telemetry
from rcs.config import RcsConfig
from rcs.haptics.matcher import Matcher
from rcs.haptics.spring import AxisSprings, reflect_decision
from rcs.supervisor import Decision, Intent, Measured, Mode, Supervisor
from vehicle.prediction import TerrainPrediction

_NEUTRAL_V_MPS = 0.02
_NEUTRAL_OMEGA_RAD_S = math.radians(2.0)
_DEADMAN, _ESTOP, _REENABLE = (
    int(CommandFlag.DEADMAN),
    int(CommandFlag.ESTOP),
    int(CommandFlag.REENABLE),
)
_COMMAND_FLAGS = tuple(CommandFlag(i) for i in range(8))  # every combination, by value
_STOP_LATCHED = int(FaultFlag.WATCHDOG_STOP_LATCHED | FaultFlag.ESTOP_LATCHED)
_NOT_ENABLED = int(FaultFlag.NOT_ENABLED)
_ESTABLISHED = LinkState.ESTABLISHED  # an Enum class attribute costs ~0.1 us a read


@dataclass
class RcsStats:
    decisions: int = 0
    commands_sent: int = 0
    telemetry_received: int = 0
    link_losses: int = 0
    restricted_steps: int = 0


@dataclass(frozen=True)
class Received:
    """The newest terrain packet and when it arrived (the RCS's clock)."""

    telemetry: Telemetry
    at_s: float
    seq: int


class RcsCore:
    def __init__(
        self,
        cfg: RcsConfig,
        psk: bytes,
        peer: Address,
        *,
        mode: str | None = None,
        random_bytes: Callable[[int], bytes] = os.urandom,
        command_period_s: float | None = None,
        start_armed: bool = False,
    ) -> None:
        self.cfg = cfg
        t_s = cfg.link.cycle_period_s
        self.link = Link.client(
            psk,
            peer,
            LinkConfig.for_cycle(t_s, cfg.link.lost_after_cycles),
            random_bytes=random_bytes,
        )
        self.mode = Mode(mode or cfg.supervisor.mode)
        self.supervisor = Supervisor(self.mode, cfg.vehicle, cfg.supervisor, cycle_s=t_s)
        p = cfg.vehicle
        self.matcher = Matcher.for_vehicle(p.v_max_mps, p.v_rev_max_mps, p.omega_max_rad_s)
        self.command_period_s = command_period_s or t_s / 2.0
        self.intent = Intent(0.0, 0.0, deadman=False)  # what the supervisor is given
        self.operator_intent = self.intent  # what the operator asked for
        self.holding = False  # holding zero until the robot reports it is enabled
        self.latest: Received | None = None
        self.decision: Decision | None = None
        self.springs: AxisSprings | None = None
        self.stats = RcsStats()
        self.on_decision: Callable[[Decision], None] | None = None  # recorder / console hook
        self._next_command: float | None = None
        self._wire_mode = SupervisorMode.from_label(self.mode.value)
        # Armed: the operator has shown neutral stick + deadman since the robot last stopped on
        # its own (or since start-up). Only an armed RCS asks the MAS to re-enable. A scripted
        # operator starts armed (its author armed it); a joystick must show neutral first.
        self.armed = start_armed

    # --- link ---------------------------------------------------------------------------------

    def connect(self, now: float) -> None:
        self.link.connect(now)
        self._next_command = now

    def receive_datagram(self, data: bytes, addr: Address, now: float) -> None:
        self.link.receive_datagram(data, addr, now)
        if self._drain(now):
            self._decide_and_send(now)  # answer a new terrain packet at once

    def get_timer(self) -> float | None:
        t, n = self.link.get_timer(), self._next_command  # asked on every event: no lists
        if t is None or n is None:
            return n if t is None else t
        return t if t < n else n

    def handle_timer(self, now: float) -> None:
        self.link.handle_timer(now)
        self._drain(now)
        if self._next_command is not None and now >= self._next_command:
            self._decide_and_send(now)
            # absolute schedule, no drift; skip missed slots rather than bursting
            while self._next_command <= now:
                self._next_command += self.command_period_s

    def _drain(self, now: float) -> bool:
        new_terrain = False
        while (ev := self.link.next_event()) is not None:
            if isinstance(ev, MessageReceived) and ev.newest and isinstance(ev.message, Telemetry):
                self.latest = Received(ev.message, now, ev.seq)
                self.stats.telemetry_received += 1
                new_terrain = True
                if int(ev.message.faults) & _STOP_LATCHED:
                    self.armed = False  # the robot stopped itself: the operator must re-arm
            elif isinstance(ev, ConnectionLost):
                self.stats.link_losses += 1
                self.armed = False
            elif isinstance(ev, Connected):
                pass
        return new_terrain

    # --- operator and supervisor --------------------------------------------------------------

    def set_intent(self, intent: Intent) -> None:
        """The operator's intent. While the robot waits to be enabled (NOT_ENABLED) and the
        operator is armed, a neutral command with the deadman held goes out instead, until the
        robot reports it is enabled: its gate enables only on a neutral REENABLE command, and a
        scripted or eager operator may already be pushing. Not armed (after a link loss or a
        robot stop) nothing is re-enabled at all."""
        self.operator_intent = intent
        if _neutral(intent) and intent.deadman and not intent.estop and intent.input_ok:
            self.armed = True
        rx = self.latest
        self.holding = bool(
            self.armed
            and intent.deadman
            and self.link_ok
            and rx is not None
            and int(rx.telemetry.faults) & _NOT_ENABLED
        )
        if self.holding:
            intent = Intent(0.0, 0.0, deadman=True, estop=intent.estop, input_ok=intent.input_ok)
        self.intent = intent

    @property
    def link_ok(self) -> bool:
        return self.link.state is _ESTABLISHED

    def measured(self, now: float) -> tuple[TerrainPrediction | None, Measured]:
        rx = self.latest
        link = self.link
        rtt = link.rtt_smoothed_s or 0.0  # per decision: not the whole stats() snapshot
        link_ok = link.state is _ESTABLISHED
        if rx is None:
            return None, Measured(link_ok=link_ok, rtt_s=rtt)
        t = rx.telemetry
        ta = t.ta_ms / 1e3
        h = t.cg_height_m
        # positional, in Measured's field order (keywords cost more on this path)
        return t.terrain, Measured(
            t.v_mps,
            t.omega_rad_s,
            t.roll_rad,
            t.pitch_rad,
            None,  # a_mps2: not measured
            h if h > 0 else None,
            (now - rx.at_s) + ta + rtt / 2.0,
            ta,
            rtt,
            link_ok,
        )

    def step(self, now: float) -> Decision:
        """One supervisor decision from the newest packet and the operator's intent."""
        terrain, m = self.measured(now)
        d = self.supervisor.step(now, self.intent, terrain, m)
        self.decision = d
        self.springs = reflect_decision(self.matcher, d)
        self.stats.decisions += 1
        if d.restricted:
            self.stats.restricted_steps += 1
        if self.on_decision is not None:
            self.on_decision(d)
        return d

    def _decide_and_send(self, now: float) -> None:
        d = self.step(now)
        if not self.link_ok:
            return
        it = self.intent
        bits = 0  # plain ints: IntFlag's | costs ~1 us each
        if it.deadman:
            bits |= _DEADMAN
        if it.estop:
            bits |= _ESTOP
        if self.armed and it.deadman and not it.estop:
            bits |= _REENABLE
        rx = self.latest
        cmd = Command(
            d.v_mps,
            d.omega_rad_s,
            self._wire_mode,
            _COMMAND_FLAGS[bits],
            rx.telemetry.cycle if rx is not None else 0,
        )
        if self.link.send(cmd, now) is not None:
            self.stats.commands_sent += 1


def _neutral(it: Intent) -> bool:
    return abs(it.v_mps) <= _NEUTRAL_V_MPS and abs(it.omega_rad_s) <= _NEUTRAL_OMEGA_RAD_S
