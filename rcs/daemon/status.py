"""What the operator must know now: alarms with what to do, the eq 1 timing budget, and the
robot-side envelope's interventions. Pure: the daemon feeds it packets and asks for alarms.

The console shows :meth:`StatusTracker.alarms`; the daemon logs when an alarm starts and ends
(:func:`alarm_changes`). Everything here is derived from the RCS core's state (link, newest
terrain packet, supervisor decision) and the operator input's own alarms.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Literal

from protocol.messages import FaultFlag, Telemetry
from rcs.supervisor import Decision, StopKind

Level = Literal["info", "warning", "error"]

# What re-enables a robot that stopped itself, per kind of operator input.
REENABLE_HINTS = {
    "joystick": "release the stick and hold the deadman to re-enable",
    "keyboard": "press space (command to zero) to re-enable, then drive again",
    "script": "the scripted operator re-enables only through a neutral step in its script",
}


@dataclass(frozen=True)
class Alarm:
    key: str
    level: Level
    text: str
    remedy: str = ""

    def line(self) -> str:
        return f"{self.text}: {self.remedy}" if self.remedy else self.text


@dataclass(frozen=True)
class BudgetCheck:
    """Eq 1, T_s > T_a + 2 T_d, from the newest packet's T_a and the measured round trip."""

    cycle_s: float
    ta_s: float | None
    rtt_s: float | None

    @property
    def total_s(self) -> float | None:
        if self.ta_s is None or self.rtt_s is None:
            return None
        return self.ta_s + self.rtt_s

    @property
    def ok(self) -> bool | None:
        """True when it holds, False when broken, None before there is anything to check."""
        total = self.total_s
        return None if total is None else total < self.cycle_s

    @property
    def margin_s(self) -> float | None:
        total = self.total_s
        return None if total is None else self.cycle_s - total


@dataclass(frozen=True)
class EnvelopeView:
    """The robot-side envelope as the packets report it (Telemetry.envelope, ENVELOPE_ACTIVE)."""

    episodes: int = 0  # inactive -> active transitions seen
    packets: int = 0  # packets that reported an intervention
    active: bool = False  # in the newest packet
    reason: int = 0  # the newest intervention's reason code (docs/envelope.md)
    v_mps: float = math.nan  # the command it clamped to
    omega_rad_s: float = math.nan


_SENSOR_FAULTS: tuple[tuple[FaultFlag, str, Level, str, str], ...] = (
    (
        FaultFlag.CAMERA_STALE,
        "camera_stale",
        "warning",
        "camera stale on the robot: terrain unknown, the supervisor slows and stops",
        "wait for the camera to recover; check its cable if it persists",
    ),
    (
        FaultFlag.CAMERA_FAULT,
        "camera_fault",
        "error",
        "camera fault on the robot: terrain unknown, the supervisor stops",
        "check the camera and its cable",
    ),
    (
        FaultFlag.IMU_STALE,
        "imu_stale",
        "warning",
        "inclinometer stale on the robot: attitude unknown, the supervisor slows and stops",
        "wait for the inclinometer to recover; check its cable if it persists",
    ),
    (
        FaultFlag.IMU_FAULT,
        "imu_fault",
        "error",
        "inclinometer fault or unplugged on the robot: the supervisor stops",
        "check the inclinometer and its serial cable",
    ),
    (
        FaultFlag.MOTOR_FAULT,
        "motor_fault",
        "error",
        "motor controller fault on the robot",
        "check the motor controller, its power and its serial cable",
    ),
    (
        FaultFlag.MOTOR_STALE,
        "motor_stale",
        "warning",
        "no readback from the motor controller",
        "check the motor controller's serial cable",
    ),
    (
        FaultFlag.LOOP_STALL,
        "loop_stall",
        "error",
        "the robot's control loop stalled and stopped the robot",
        "check the robot's load and logs (journalctl -u mas)",
    ),
)


class StatusTracker:
    """Per-packet bookkeeping (eq 1 streak, envelope episodes) and the alarm list.

    ``input_kind`` (joystick, keyboard or script) picks the re-enable hint shown with every
    latched stop.
    """

    def __init__(
        self,
        cycle_s: float,
        *,
        budget_violations: int = 3,
        input_kind: str = "joystick",
        connect_grace_s: float = 2.0,
    ) -> None:
        self.cycle_s = cycle_s
        self.budget_violations = budget_violations
        self.hint = REENABLE_HINTS.get(input_kind, REENABLE_HINTS["joystick"])
        self.input_kind = input_kind
        self.connect_grace_s = connect_grace_s
        self.budget = BudgetCheck(cycle_s, None, None)
        self.budget_streak = 0  # consecutive packets breaking eq 1
        self.budget_broken_packets = 0
        self.packets = 0
        self.envelope = EnvelopeView()

    def on_packet(self, telemetry: Telemetry, rtt_s: float | None) -> None:
        """A new (newest) terrain packet arrived."""
        self.packets += 1
        self.budget = BudgetCheck(self.cycle_s, telemetry.ta_ms / 1e3, rtt_s)
        if self.budget.ok is False:
            self.budget_streak += 1
            self.budget_broken_packets += 1
        else:
            self.budget_streak = 0
        env = telemetry.envelope
        active = bool(telemetry.faults & FaultFlag.ENVELOPE_ACTIVE) or env.reason != 0
        e = self.envelope
        if active:
            self.envelope = EnvelopeView(
                e.episodes + (0 if e.active else 1),
                e.packets + 1,
                True,
                env.reason,
                env.v_mps,
                env.omega_rad_s,
            )
        elif e.active:
            self.envelope = EnvelopeView(
                e.episodes, e.packets, False, e.reason, e.v_mps, e.omega_rad_s
            )

    def alarms(
        self,
        *,
        link_established: bool,
        ever_connected: bool,
        connecting_s: float,
        peer: str,
        decision: Decision | None,
        telemetry: Telemetry | None,
        operator_alarms: Sequence[str] = (),
    ) -> list[Alarm]:
        """Everything wrong now, worst first; each latched stop says how to re-enable."""
        out: list[Alarm] = []
        hint = self.hint
        if not link_established:
            if ever_connected:
                out.append(
                    Alarm(
                        "link_lost",
                        "error",
                        "link lost: no valid packet from the robot, which stops by its watchdog",
                        f"check the network and the MAS; when the link returns, {hint}",
                    )
                )
            elif connecting_s > self.connect_grace_s:
                out.append(
                    Alarm(
                        "no_answer",
                        "warning",
                        f"no answer from the MAS at {peer}",
                        "check that it runs, the address (--peer / [link] peer) and that both "
                        "sides use the same key file",
                    )
                )
        out.extend(self._operator_alarms(operator_alarms))
        if decision is not None:
            out.extend(self._decision_alarms(decision, link_established))
        if self.budget_streak >= self.budget_violations or (
            decision is not None and decision.degraded
        ):
            b = self.budget
            total = b.total_s
            detail = "" if total is None else f" ({1e3 * total:.1f} ms >= {1e3 * b.cycle_s:.0f} ms)"
            out.append(
                Alarm(
                    "timing_budget",
                    "warning",
                    f"timing budget T_s > T_a + 2 T_d broken{detail}: the supervisor slows down",
                    "check the network latency and the robot's load",
                )
            )
        if telemetry is not None and link_established:
            out.extend(self._robot_alarms(telemetry))
        return _dedupe(out)

    def _operator_alarms(self, names: Iterable[str]) -> list[Alarm]:
        out: list[Alarm] = []
        for name in names:
            if name == "joystick_lost":
                out.append(
                    Alarm(
                        "joystick_lost",
                        "error",
                        "joystick unplugged or lost: stopped",
                        f"plug it back in, then {self.hint}",
                    )
                )
            elif name == "estop":
                how = (
                    "press r with the command at zero"
                    if self.input_kind == "keyboard"
                    else ("reset the e-stop with the stick at neutral")
                )
                out.append(Alarm("estop", "error", "e-stop latched by the operator", how))
            else:
                out.append(Alarm(name, "warning", name.replace("_", " ")))
        return out

    def _decision_alarms(self, d: Decision, link_established: bool) -> list[Alarm]:
        stop = d.stop
        if stop is StopKind.FAULT:
            return [
                Alarm(
                    "supervisor_fault",
                    "error",
                    f"supervisor fault: {d.fault}",
                    "return the stick to neutral to clear it",
                )
            ]
        if stop is StopKind.WATCHDOG and link_established:
            if self.packets == 0:  # just connected: the first packet is on its way
                return [Alarm("no_terrain_yet", "info", "waiting for the first terrain packet")]
            return [
                Alarm(
                    "terrain_timeout",
                    "error",
                    "no fresh terrain packet: commanding zero",
                    "check the MAS (its camera cycle) and the network",
                )
            ]
        if stop is StopKind.INPUT:
            return [
                Alarm(
                    "joystick_lost",
                    "error",
                    "input device lost: stopped",
                    f"plug it back in, then {self.hint}",
                )
            ]
        if stop is StopKind.DEADMAN:
            return [Alarm("deadman", "info", "deadman released: stopped", "hold it to drive")]
        return []

    def _robot_alarms(self, t: Telemetry) -> list[Alarm]:
        f = t.faults
        out: list[Alarm] = []
        for flag, key, level, text, remedy in _SENSOR_FAULTS:
            if f & flag:
                out.append(Alarm(key, level, text, remedy))
        if f & FaultFlag.ESTOP_LATCHED:
            out.append(
                Alarm(
                    "robot_estop",
                    "error",
                    "e-stop latched on the robot",
                    f"release the e-stop, then {self.hint}",
                )
            )
        if f & FaultFlag.WATCHDOG_STOP_LATCHED:
            out.append(
                Alarm(
                    "robot_stopped",
                    "error",
                    "the robot stopped itself (command watchdog or link loss) and stays stopped",
                    self.hint,
                )
            )
        elif f & FaultFlag.NOT_ENABLED:
            out.append(Alarm("not_enabled", "warning", "the robot waits to be enabled", self.hint))
        if f & FaultFlag.TIMING_BUDGET:
            out.append(
                Alarm(
                    "timing_budget",
                    "warning",
                    "timing budget broken (robot side)",
                    "check the network latency and the robot's load",
                )
            )
        env = self.envelope
        if env.active:
            out.append(
                Alarm(
                    "envelope",
                    "info",
                    f"robot-side envelope limited the command (reason {env.reason}) to "
                    f"{env.v_mps:+.2f} m/s, {math.degrees(env.omega_rad_s):+.0f} deg/s",
                )
            )
        return out


def _dedupe(alarms: list[Alarm]) -> list[Alarm]:
    seen: set[str] = set()
    out: list[Alarm] = []
    for a in alarms:
        if a.key not in seen:
            seen.add(a.key)
            out.append(a)
    order = {"error": 0, "warning": 1, "info": 2}
    return sorted(out, key=lambda a: order[a.level])


def alarm_changes(
    before: Sequence[Alarm], after: Sequence[Alarm]
) -> tuple[list[Alarm], list[Alarm]]:
    """(raised, cleared) between two alarm lists, by key: for logging each alarm once."""
    old = {a.key: a for a in before}
    new = {a.key: a for a in after}
    return [a for k, a in new.items() if k not in old], [a for k, a in old.items() if k not in new]
