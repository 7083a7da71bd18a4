"""The link's messages: small frozen dataclasses with the wire range of every field.

Each field's ``metadata["wire"]`` is a :class:`WireSpec`: how the codec puts it on the wire and the
range a value must lie in. Encoding a value outside its range raises (a local bug); receiving one
drops the datagram and counts it (a misbehaving peer). Field order is wire order: the codec packs
each message as a msgpack positional array, so reordering fields is a protocol version change.

Units follow the project's names (``_mps``, ``_rad``, ``_rad_s``, ``_s``, ``_ms``, ``_m``).
Signs follow ``vehicle``: positive pitch = nose down, positive roll = left side up, positive omega =
left turn.
"""

# The _f32/_uint/... helpers below return dataclasses.field(...) objects, which ruff cannot see.
# ruff: noqa: RUF009

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum, IntEnum, IntFlag
from typing import Any, Final

from vehicle.prediction import TerrainPrediction

# Wire ranges. Generous against the vehicle (v_max 0.86 m/s, omega_max 90 deg/s) so a faster robot
# fits, tight enough that a garbage value is caught.
SPEED_LIMIT_MPS: Final = 20.0
TURN_RATE_LIMIT_RAD_S: Final = 20.0
ANGLE_LIMIT_RAD: Final = math.pi
DISTANCE_LIMIT_M: Final = 30.0  # beyond any laser reach; callers clamp farther distances
TIME_LIMIT_S: Final = 1e9  # MAS monotonic timestamp, about 31 years
HOLD_LIMIT_S: Final = 60.0  # echo hold time; older echoes are not sent
TA_LIMIT_MS: Final = 10_000.0
CG_HEIGHT_LIMIT_M: Final = 5.0
NONCE_LEN: Final = 16
PROOF_LEN: Final = 16
U32_MAX: Final = 2**32 - 1
U64_MAX: Final = 2**64 - 1


class Kind(Enum):
    UINT = "uint"  # int in [lo, hi]
    F32 = "f32"  # finite float in [lo, hi], sent as float32
    TIME_US = "time_us"  # float seconds in [lo, hi], sent as integer microseconds
    FLAGS = "flags"  # IntFlag using only defined bits
    ENUM = "enum"  # IntEnum member
    BLOB = "blob"  # bytes of exactly `size`
    NESTED = "nested"  # another wire dataclass, as a sub-array
    TERRAIN = "terrain"  # vehicle.prediction.TerrainPrediction, quantised (see codec)


@dataclass(frozen=True)
class WireSpec:
    kind: Kind
    lo: float = 0
    hi: float = 0
    cls: type[Any] | None = None  # enum, flag or nested dataclass
    size: int = 0  # BLOB length


def _uint(hi: int, *, lo: int = 0, required: bool = False) -> Any:
    meta = {"wire": WireSpec(Kind.UINT, lo, hi)}
    return field(metadata=meta) if required else field(default=lo, metadata=meta)


def _f32(lo: float, hi: float, default: float = 0.0) -> Any:
    return field(default=default, metadata={"wire": WireSpec(Kind.F32, lo, hi)})


def _time_us(hi: float, default: float = 0.0) -> Any:
    return field(default=default, metadata={"wire": WireSpec(Kind.TIME_US, 0.0, hi)})


def _flags(cls: type[IntFlag], bits: int) -> Any:
    return field(default=cls(0), metadata={"wire": WireSpec(Kind.FLAGS, 0, 2**bits - 1, cls=cls)})


def _enum(default: IntEnum) -> Any:
    return field(default=default, metadata={"wire": WireSpec(Kind.ENUM, cls=type(default))})


def _blob(size: int) -> Any:
    return field(metadata={"wire": WireSpec(Kind.BLOB, size=size)})


def _nested(cls: type[Any]) -> Any:
    return field(default_factory=cls, metadata={"wire": WireSpec(Kind.NESTED, cls=cls)})


def _terrain() -> Any:
    return field(
        default_factory=TerrainPrediction.unknown, metadata={"wire": WireSpec(Kind.TERRAIN)}
    )


class FaultFlag(IntFlag):
    """MAS validity and fault bits in every Telemetry (uint16 on the wire)."""

    NONE = 0
    CAMERA_STALE = 1 << 0
    IMU_STALE = 1 << 1
    IMU_FAULT = 1 << 2
    MOTOR_FAULT = 1 << 3
    WATCHDOG_STOP_LATCHED = 1 << 4  # command watchdog stopped the robot; re-enable to move
    COMMAND_REJECTED = 1 << 5  # the last command was refused (e.g. stale, or while latched)
    CAMERA_FAULT = 1 << 6
    ESTOP_LATCHED = 1 << 7
    TIMING_BUDGET = 1 << 8  # T_s > T_a + 2 T_d (eq 1) broken repeatedly
    MOTOR_STALE = 1 << 9  # no readback from the motor controller
    LOOP_STALL = 1 << 10
    NOT_ENABLED = 1 << 11  # never moved since boot / link return: waits for re-enable
    ENVELOPE_ACTIVE = 1 << 12  # the robot-side envelope changed the command this cycle


class CommandFlag(IntFlag):
    """Operator state bits in every Command (uint8 on the wire)."""

    NONE = 0
    DEADMAN = 1 << 0  # hold-to-drive button held
    ESTOP = 1 << 1  # e-stop pressed (latches on the MAS)
    REENABLE = 1 << 2  # operator asks to clear a latched watchdog/e-stop stop


class SupervisorMode(IntEnum):
    """The RCS supervisor mode that produced a Command (DESIGN.md §3)."""

    NONE = 0
    INCLINOMETER = 1
    PAPER = 2
    FULL = 3

    @property
    def label(self) -> str:
        return self.name.lower()

    @classmethod
    def from_label(cls, label: str) -> SupervisorMode:
        return cls[label.upper()]


class EStopReason(IntEnum):
    UNSPECIFIED = 0
    OPERATOR = 1  # the operator's e-stop button
    ROBOT = 2  # the MAS stopped on its own (local fault, envelope)
    SUPERVISOR = 3  # the RCS software decided (e.g. joystick unplugged)


@dataclass(frozen=True)
class Echo:
    """The newest sequence this side has received from the peer and how long it held it.

    The link fills it in on every send; the peer's RTT is ``now - sent_at[seq] - hold_s``.
    ``seq == 0`` means nothing to echo.
    """

    seq: int = _uint(U64_MAX)
    hold_s: float = _time_us(HOLD_LIMIT_S)


@dataclass(frozen=True)
class Envelope:
    """The robot-side safety envelope's intervention: why it changed the command, and to what.

    Sent in every Telemetry; ``FaultFlag.ENVELOPE_ACTIVE`` is set when the envelope changed the
    command at least once since the previous packet (``reason``, ``v_mps`` and ``omega_rad_s``
    are then the last changed motor step's), or while its cut-off is latched.
    ``reason`` (mas.safety.EnvelopeReason; docs/envelope.md; never renumbered, only added to):

    - 0 none: no intervention;
    - 1 hazard_static: stopping before terrain where standing still tips over;
    - 2 hazard_pitch: stopping before Table 2 "stop" terrain (cannot brake there);
    - 3 hazard_roll: stopping before Table 3 C1/C2 terrain;
    - 4 hold: Table 2 potential CW nearby, no acceleration;
    - 5 turn: omega beyond a sample's eq 29 bound (Table 3 B1/B2);
    - 6 unknown_terrain: stopping before terrain never sensed;
    - 7 crawl: the terrain prediction is unknown or stale;
    - 8 reverse_cap: reversing faster than the known terrain behind allows;
    - 9 terrain_fault: a sensor fault, no motion;
    - 10 vehicle_limit: beyond v_max / v_rev_max / omega_max;
    - 11 accel_pitch: acceleration held to the pitch bound;
    - 12 brake_pitch: braking held to the pitch bound (a gentler stop than commanded);
    - 20 cutoff_static, 21 cutoff_rate: the measured attitude is past a static limit, or its
      rate shows tip onset: motors stopped, latched as a local fault (v and omega 0).

    ``v_mps`` / ``omega_rad_s``: the command as the envelope let it through (the clamped target;
    for 11 and 12 the speed the motors are held at).
    """

    reason: int = _uint(255)
    v_mps: float = _f32(-SPEED_LIMIT_MPS, SPEED_LIMIT_MPS)
    omega_rad_s: float = _f32(-TURN_RATE_LIMIT_RAD_S, TURN_RATE_LIMIT_RAD_S)


@dataclass(frozen=True)
class Telemetry:
    """The terrain packet, MAS -> RCS, once per cycle k."""

    cycle: int = _uint(U32_MAX)
    mas_time_s: float = _time_us(TIME_LIMIT_S)  # MAS monotonic clock when sent
    v_mps: float = _f32(-SPEED_LIMIT_MPS, SPEED_LIMIT_MPS)  # measured
    omega_rad_s: float = _f32(-TURN_RATE_LIMIT_RAD_S, TURN_RATE_LIMIT_RAD_S)  # measured
    roll_rad: float = _f32(-ANGLE_LIMIT_RAD, ANGLE_LIMIT_RAD)  # inclinometer, in {B}
    pitch_rad: float = _f32(-ANGLE_LIMIT_RAD, ANGLE_LIMIT_RAD)
    faults: FaultFlag = _flags(FaultFlag, 16)
    ta_ms: float = _f32(0.0, TA_LIMIT_MS)  # measured T_a of this cycle
    cg_height_m: float = _f32(0.0, CG_HEIGHT_LIMIT_M)  # current CG height h
    terrain: TerrainPrediction = _terrain()
    envelope: Envelope = _nested(Envelope)
    echo: Echo = _nested(Echo)  # newest Command sequence received (stamped by the link)


@dataclass(frozen=True)
class Command:
    """The velocity command V_d, RCS -> MAS, sent on the RCS's own timer (every T_s/2)."""

    v_mps: float = _f32(-SPEED_LIMIT_MPS, SPEED_LIMIT_MPS)
    omega_rad_s: float = _f32(-TURN_RATE_LIMIT_RAD_S, TURN_RATE_LIMIT_RAD_S)
    supervisor: SupervisorMode = _enum(SupervisorMode.FULL)
    flags: CommandFlag = _flags(CommandFlag, 8)
    terrain_cycle: int = _uint(U32_MAX)  # Telemetry.cycle the supervisor decided on; 0 = none
    echo: Echo = _nested(Echo)  # newest Telemetry sequence received (stamped by the link)


@dataclass(frozen=True)
class EStop:
    """Emergency stop, either direction. The MAS latches it; repeat it until acknowledged."""

    reason: EStopReason = _enum(EStopReason.OPERATOR)


@dataclass(frozen=True)
class Heartbeat:
    """Sent by the link itself when it has sent nothing for a heartbeat interval."""

    echo: Echo = _nested(Echo)


@dataclass(frozen=True)
class ClientHello:
    """Handshake 1, RCS -> MAS: a fresh nonce, authenticated with the handshake key."""

    nonce: bytes = _blob(NONCE_LEN)


@dataclass(frozen=True)
class ServerHello:
    """Handshake 2, MAS -> RCS: the server's nonce, the new session id, and a key proof."""

    client_nonce: bytes = _blob(NONCE_LEN)
    server_nonce: bytes = _blob(NONCE_LEN)
    session_id: int = _uint(U32_MAX, lo=1, required=True)
    proof: bytes = _blob(PROOF_LEN)


@dataclass(frozen=True)
class ClientConfirm:
    """Handshake 3, RCS -> MAS, the first datagram of the new session (session keys)."""

    proof: bytes = _blob(PROOF_LEN)


Message = Telemetry | Command | EStop | Heartbeat | ClientHello | ServerHello | ClientConfirm
AppMessage = Telemetry | Command | EStop  # what applications send and receive


class MsgType(IntEnum):
    """The header's type byte."""

    CLIENT_HELLO = 1
    SERVER_HELLO = 2
    CLIENT_CONFIRM = 3
    HEARTBEAT = 4
    TELEMETRY = 5
    COMMAND = 6
    ESTOP = 7

    @property
    def is_handshake(self) -> bool:
        """Authenticated with the PSK's handshake key (header session 0), not a session key."""
        return self in (MsgType.CLIENT_HELLO, MsgType.SERVER_HELLO)


MESSAGE_CLASSES: Final[dict[MsgType, type[Any]]] = {
    MsgType.CLIENT_HELLO: ClientHello,
    MsgType.SERVER_HELLO: ServerHello,
    MsgType.CLIENT_CONFIRM: ClientConfirm,
    MsgType.HEARTBEAT: Heartbeat,
    MsgType.TELEMETRY: Telemetry,
    MsgType.COMMAND: Command,
    MsgType.ESTOP: EStop,
}
MESSAGE_TYPES: Final[dict[type[Any], MsgType]] = {c: t for t, c in MESSAGE_CLASSES.items()}

# Who may send what: the RCS is the client, the MAS the server.
CLIENT_SENDS: Final = frozenset(
    {
        MsgType.CLIENT_HELLO,
        MsgType.CLIENT_CONFIRM,
        MsgType.HEARTBEAT,
        MsgType.COMMAND,
        MsgType.ESTOP,
    }
)
SERVER_SENDS: Final = frozenset(
    {MsgType.SERVER_HELLO, MsgType.HEARTBEAT, MsgType.TELEMETRY, MsgType.ESTOP}
)


def clamp_distance(d_m: float) -> float:
    """Clamp a path distance into the wire range (far terrain is simply 'far').

    NaN stays NaN, so the encoder refuses it loudly instead of it passing for 'far'.
    """
    if math.isnan(d_m):
        return d_m
    return max(-DISTANCE_LIMIT_M, min(DISTANCE_LIMIT_M, d_m))
