"""The wire codec: round trips, ranges, rejections, and the 200-byte cap."""

from __future__ import annotations

import math
import struct
from dataclasses import replace
from typing import Any

import msgpack  # type: ignore[import-untyped]
import pytest
from hypothesis import given, settings

from protocol import auth, codec, wiresize
from protocol.errors import DecodeError, EncodeError, RejectReason
from protocol.messages import (
    MESSAGE_CLASSES,
    MESSAGE_TYPES,
    ClientHello,
    Command,
    CommandFlag,
    Echo,
    Envelope,
    EStop,
    EStopReason,
    FaultFlag,
    Heartbeat,
    MsgType,
    ServerHello,
    SupervisorMode,
    Telemetry,
)
from tests.protocol.strategies import any_message, assert_close, message_strategy
from vehicle.prediction import SampleFlag, TerrainPrediction, TerrainSample, TerrainStatus

KEY = bytes(range(32))


def terrain(n: int = 3) -> TerrainPrediction:
    """Samples on the wire's grid (whole mm, whole angle steps), so they round-trip exactly."""
    lsb = codec.ANGLE_LSB_RAD
    samples = tuple(
        TerrainSample(
            0.25 * i,
            100 * i * lsb,
            -250 * i * lsb,
            SampleFlag.CURRENT if i == 0 else SampleFlag.NONE,
        )
        for i in range(n)
    )
    return TerrainPrediction(TerrainStatus.OK, samples, 1.5, 1.25, 0.375)


TELEMETRY = Telemetry(
    cycle=42,
    mas_time_s=12.5,
    v_mps=0.5,
    omega_rad_s=-0.25,
    roll_rad=0.125,
    pitch_rad=-0.0625,
    faults=FaultFlag.CAMERA_STALE | FaultFlag.TIMING_BUDGET,
    ta_ms=37.5,
    cg_height_m=0.75,
    terrain=terrain(),
    envelope=Envelope(3, 0.25, 0.0),
    echo=Echo(7, 0.002),
)
COMMAND = Command(0.5, 0.75, SupervisorMode.PAPER, CommandFlag.DEADMAN, 41, Echo(9, 0.001))


@pytest.mark.parametrize(
    "msg",
    [
        TELEMETRY,
        Telemetry(),
        COMMAND,
        Command(),
        EStop(EStopReason.SUPERVISOR),
        Heartbeat(Echo(2**64 - 1, 60.0)),
        ClientHello(b"\x01" * 16),
        ServerHello(b"\x02" * 16, b"\x03" * 16, 99, b"\x04" * 16),
    ],
    ids=lambda m: type(m).__name__,
)
def test_table_round_trip_exact(msg: Any) -> None:
    """Values exactly representable on the wire come back unchanged, through a full datagram."""
    datagram = codec.encode_datagram(msg, 5, 6, KEY)
    msg_type, session, counter, decoded = codec.open_datagram(datagram, KEY)
    assert (msg_type, session, counter) == (MESSAGE_TYPES[type(msg)], 5, 6)
    assert decoded == msg


def test_quantisation_steps() -> None:
    """Samples come back within 0.5 mm and pi/65534 rad; float32 fields within float32 rounding."""
    msg = replace(
        TELEMETRY,
        v_mps=0.1,
        terrain=TerrainPrediction(TerrainStatus.OK, (TerrainSample(1.23456, 0.1, -0.3),), 2.0),
    )
    out = codec.decode_body(MsgType.TELEMETRY, codec.encode_body(msg))
    assert isinstance(out, Telemetry)
    s = out.terrain.samples[0]
    assert abs(s.distance_m - 1.23456) <= 0.0005
    assert abs(s.roll_rad - 0.1) <= math.pi / 65534
    assert out.v_mps == struct.unpack(">f", struct.pack(">f", 0.1))[0]


@pytest.mark.parametrize(
    ("msg", "fragment"),
    [
        (Command(v_mps=20.5), "Command.v_mps: 20.5 is outside"),
        (Command(v_mps=math.nan), "Command.v_mps: nan is not finite"),
        (Command(omega_rad_s=-math.inf), "not finite"),
        (Command(v_mps="1"), "expected a float"),  # type: ignore[arg-type]
        (Command(flags=CommandFlag(0) | 0x80), "undefined flag bits"),
        (Command(supervisor=7), "is not a SupervisorMode"),  # type: ignore[arg-type]
        (Command(terrain_cycle=2**32), "Command.terrain_cycle"),
        (Command(terrain_cycle=True), "expected an int"),
        (Telemetry(roll_rad=3.2), "Telemetry.roll_rad"),
        (Telemetry(mas_time_s=-1.0), "Telemetry.mas_time_s"),
        (Telemetry(cg_height_m=-0.1), "cg_height_m"),
        (Telemetry(echo=Echo(hold_s=61.0)), "Telemetry.echo.hold_s"),
        (Telemetry(envelope=Envelope(reason=256)), "Telemetry.envelope.reason"),
        (
            Telemetry(terrain=TerrainPrediction(TerrainStatus.OK, (TerrainSample(31.0, 0, 0),))),
            "Telemetry.terrain.samples[0].distance_m",
        ),
        (
            Telemetry(
                terrain=TerrainPrediction(TerrainStatus.OK, (TerrainSample(1, math.nan, 0),))
            ),
            "samples[0].roll_rad: nan is not finite",
        ),
        (
            Telemetry(terrain=TerrainPrediction(TerrainStatus.OK, unknown_distance_m=math.inf)),
            "unknown_distance_m",
        ),
        (
            Telemetry(terrain=TerrainPrediction(TerrainStatus.OK, known_behind_m=-1.0)),
            "known_behind_m",
        ),
        (ClientHello(b"short"), "expected 16 bytes"),
        (Telemetry(envelope=Echo()), "expected a Envelope"),  # type: ignore[arg-type]
    ],
)
def test_encode_refuses_bad_fields(msg: Any, fragment: str) -> None:
    """Out-of-range, non-finite or mistyped fields raise EncodeError naming the field."""
    with pytest.raises(EncodeError, match=None) as info:
        codec.encode_datagram(msg, 1, 1, KEY)
    assert fragment in str(info.value)


def test_encode_refuses_non_messages_and_bad_header_fields() -> None:
    """Only protocol messages encode, and the session id and counter must fit u32 / u64."""
    with pytest.raises(EncodeError):
        codec.encode_body(Echo())  # type: ignore[arg-type]
    with pytest.raises(EncodeError):
        codec.encode_datagram(Command(), 2**32, 1, KEY)
    with pytest.raises(EncodeError):
        codec.encode_datagram(Command(), 1, -1, KEY)


def _body(values: list[Any]) -> bytes:
    out: bytes = msgpack.packb(values, use_single_float=True, use_bin_type=True)
    return out


def _command_values(**over: Any) -> list[Any]:
    base = {"v": 0.5, "w": 0.0, "sup": 3, "flags": 1, "cycle": 0, "echo": [0, 0]}
    base.update(over)
    return list(base.values())


def _samples(*records: tuple[int, int, int, int]) -> bytes:
    return b"".join(struct.pack(">hhhB", *r) for r in records)


def _telemetry_values(**over: Any) -> list[Any]:
    base: dict[str, Any] = {
        "cycle": 1,
        "t": 0,
        "v": 0.0,
        "w": 0.0,
        "roll": 0.0,
        "pitch": 0.0,
        "faults": 0,
        "ta": 0.0,
        "cg": 0.7,
        "terrain": [0, b"", 0.0, 0.0, 0.0],
        "env": [0, 0.0, 0.0],
        "echo": [0, 0],
    }
    base.update(over)
    return list(base.values())


@pytest.mark.parametrize(
    ("msg_type", "body", "reason"),
    [
        (MsgType.COMMAND, b"\xc1", RejectReason.MALFORMED),  # never-used msgpack byte
        (MsgType.COMMAND, b"", RejectReason.MALFORMED),
        (MsgType.COMMAND, _body(_command_values()) + b"\x00", RejectReason.MALFORMED),
        (MsgType.COMMAND, _body(_command_values()[:-1]), RejectReason.MALFORMED),
        (MsgType.COMMAND, _body([*_command_values(), 1]), RejectReason.MALFORMED),
        (MsgType.COMMAND, _body({"v": 1.0}), RejectReason.MALFORMED),  # type: ignore[arg-type]
        (MsgType.COMMAND, _body(_command_values(v=1)), RejectReason.MALFORMED),  # int for float
        (MsgType.COMMAND, _body(_command_values(v=math.nan)), RejectReason.NON_FINITE),
        (MsgType.COMMAND, _body(_command_values(w=math.inf)), RejectReason.NON_FINITE),
        (MsgType.COMMAND, _body(_command_values(v=25.0)), RejectReason.OUT_OF_RANGE),
        (MsgType.COMMAND, _body(_command_values(sup=9)), RejectReason.OUT_OF_RANGE),
        (MsgType.COMMAND, _body(_command_values(flags=0x10)), RejectReason.OUT_OF_RANGE),
        (MsgType.COMMAND, _body(_command_values(flags=True)), RejectReason.MALFORMED),
        (MsgType.COMMAND, _body(_command_values(cycle=-1)), RejectReason.OUT_OF_RANGE),
        (MsgType.COMMAND, _body(_command_values(echo=[0])), RejectReason.MALFORMED),
        (MsgType.COMMAND, _body(_command_values(echo=[1, 61_000_000])), RejectReason.OUT_OF_RANGE),
        (MsgType.COMMAND, _body(_command_values(echo="xx")), RejectReason.MALFORMED),
        (MsgType.TELEMETRY, _body(_telemetry_values(faults=1 << 15)), RejectReason.OUT_OF_RANGE),
        (MsgType.TELEMETRY, _body(_telemetry_values(roll=3.5)), RejectReason.OUT_OF_RANGE),
        (MsgType.TELEMETRY, _body(_telemetry_values(t=-5)), RejectReason.OUT_OF_RANGE),
        (
            MsgType.TELEMETRY,
            _body(_telemetry_values(terrain=[9, b"", 0.0, 0.0, 0.0])),
            RejectReason.OUT_OF_RANGE,
        ),
        (
            MsgType.TELEMETRY,
            _body(_telemetry_values(terrain=[0, b"\x00" * 8, 0.0, 0.0, 0.0])),
            RejectReason.MALFORMED,
        ),
        (
            MsgType.TELEMETRY,
            _body(_telemetry_values(terrain=[0, _samples((0, 0, 0, 0)) * 9, 0.0, 0.0, 0.0])),
            RejectReason.MALFORMED,
        ),
        (
            MsgType.TELEMETRY,
            _body(_telemetry_values(terrain=[0, _samples((30001, 0, 0, 0)), 0.0, 0.0, 0.0])),
            RejectReason.OUT_OF_RANGE,
        ),
        (
            MsgType.TELEMETRY,
            _body(_telemetry_values(terrain=[0, _samples((0, -32768, 0, 0)), 0.0, 0.0, 0.0])),
            RejectReason.OUT_OF_RANGE,
        ),
        (
            MsgType.TELEMETRY,
            _body(_telemetry_values(terrain=[0, _samples((0, 0, 0, 0x10)), 0.0, 0.0, 0.0])),
            RejectReason.OUT_OF_RANGE,
        ),
        (
            MsgType.TELEMETRY,
            _body(_telemetry_values(terrain=[0, b"", -0.5, 0.0, 0.0])),
            RejectReason.OUT_OF_RANGE,
        ),
        (
            MsgType.TELEMETRY,
            _body(_telemetry_values(terrain=[0, b"", 0.0, math.nan, 0.0])),
            RejectReason.NON_FINITE,
        ),
        (MsgType.TELEMETRY, _body(_telemetry_values(terrain=[0, b""])), RejectReason.MALFORMED),
        (MsgType.CLIENT_HELLO, _body([b"\x00" * 15]), RejectReason.MALFORMED),
        (MsgType.CLIENT_HELLO, _body(["x" * 16]), RejectReason.MALFORMED),
        (MsgType.CLIENT_HELLO, b"\x91\xd9\x10" + b"\xff" * 16, RejectReason.MALFORMED),  # bad utf-8
        (
            MsgType.SERVER_HELLO,
            _body([b"a" * 16, b"b" * 16, 0, b"c" * 16]),
            RejectReason.OUT_OF_RANGE,
        ),
        (MsgType.HEARTBEAT, b"\x91" * 150 + b"\x90", RejectReason.MALFORMED),  # deep nesting
        (MsgType.HEARTBEAT, b"\x91\xd7\xff" + b"\x00" * 8, RejectReason.MALFORMED),  # timestamp ext
    ],
)
def test_decode_rejects_with_reason(msg_type: MsgType, body: bytes, reason: RejectReason) -> None:
    """Each kind of bad body raises DecodeError with its specific reason, never anything else."""
    with pytest.raises(DecodeError) as info:
        codec.decode_body(msg_type, body)
    assert info.value.reason is reason


@pytest.mark.parametrize(
    ("datagram", "reason"),
    [
        (b"\x01" * 201, RejectReason.OVERSIZE),
        (b"\x01\x04" + b"\x00" * 27, RejectReason.TOO_SHORT),
        (b"", RejectReason.TOO_SHORT),
        (b"\x02\x04" + b"\x00" * 40, RejectReason.BAD_VERSION),
        (b"\x01\x00" + b"\x00" * 40, RejectReason.UNKNOWN_TYPE),
        (b"\x01\x63" + b"\x00" * 40, RejectReason.UNKNOWN_TYPE),
    ],
)
def test_header_rejects(datagram: bytes, reason: RejectReason) -> None:
    """Size, version and type are checked before anything else is looked at."""
    with pytest.raises(DecodeError) as info:
        codec.parse_header(datagram)
    assert info.value.reason is reason


def test_decoded_extremes_re_encode() -> None:
    """float32(pi) > pi, but a decoded message always re-encodes (values are clamped to range)."""
    for cls in MESSAGE_CLASSES.values():
        body = codec.encode_body(wiresize.largest_message(cls))
        again = codec.encode_body(codec.decode_body(MESSAGE_TYPES[cls], body))
        assert again == body


@pytest.mark.parametrize("cls", list(MESSAGE_CLASSES.values()), ids=lambda c: c.__name__)
def test_largest_message_fits_cap(cls: type[Any]) -> None:
    """Every field at its maximum (8 samples, max counters) still fits 200 bytes with the tag."""
    datagram = wiresize.largest_datagram(cls)
    assert len(datagram) <= codec.MAX_DATAGRAM
    assert codec.open_datagram(datagram, b"\x00" * 32)[3] is not None


def test_telemetry_worst_case_size() -> None:
    """The worst-case Telemetry is 181 bytes, leaving 19 bytes under the cap (docs/protocol.md)."""
    assert wiresize.max_sizes()["Telemetry"] == 181


def test_encoder_refuses_over_cap(monkeypatch: pytest.MonkeyPatch) -> None:
    """A datagram over the cap raises instead of being sent (cap lowered to exercise it)."""
    monkeypatch.setattr(codec, "MAX_DATAGRAM", 100)
    with pytest.raises(EncodeError, match="over the 100-byte cap"):
        codec.encode_datagram(wiresize.largest_message(Telemetry), 1, 1, KEY)


def test_tag_covers_header_and_body() -> None:
    """Changing any byte of header, body or tag makes the datagram fail authentication."""
    datagram = codec.encode_datagram(COMMAND, 3, 4, KEY)
    for i in range(len(datagram)):
        bad = bytearray(datagram)
        bad[i] ^= 0x01
        assert not auth.verify(KEY, bytes(bad))
    assert auth.verify(KEY, datagram)


@settings(max_examples=300, deadline=None)
@given(any_message)
def test_round_trip_every_type(msg: Any) -> None:
    """Any valid message decodes to itself up to quantisation, and re-encodes to the same bytes."""
    body = codec.encode_body(msg)
    decoded = codec.decode_body(MESSAGE_TYPES[type(msg)], body)
    assert_close(msg, decoded)
    assert codec.encode_body(decoded) == body


@settings(max_examples=200, deadline=None)
@given(message_strategy(Telemetry))
def test_no_telemetry_exceeds_the_largest(msg: Telemetry) -> None:
    """No generated Telemetry encodes longer than wiresize's worst case."""
    assert (
        len(codec.encode_datagram(msg, 2**32 - 1, 2**64 - 1, KEY))
        <= wiresize.max_sizes()["Telemetry"]
    )


def test_clamp_distance_makes_far_terrain_encodable() -> None:
    """Senders clamp distances beyond 30 m (e.g. infinity = 'no unknown terrain') into range."""
    from protocol.messages import DISTANCE_LIMIT_M, clamp_distance

    far = TerrainPrediction(TerrainStatus.OK, (), clamp_distance(math.inf), clamp_distance(42.0))
    out = codec.decode_body(MsgType.TELEMETRY, codec.encode_body(Telemetry(terrain=far)))
    assert isinstance(out, Telemetry)
    assert out.terrain.unknown_distance_m == out.terrain.sensed_distance_m == DISTANCE_LIMIT_M
    assert clamp_distance(-50.0) == -DISTANCE_LIMIT_M and clamp_distance(1.5) == 1.5
    assert math.isnan(clamp_distance(math.nan))  # never silently 'far'


def _parts(obj: Any) -> list[Any]:
    """An object's class, its instance dict and, for nested wire objects, theirs, recursively."""
    if hasattr(obj, "__dataclass_fields__"):
        return [type(obj), {k: _parts(v) for k, v in vars(obj).items()}]
    if isinstance(obj, tuple):
        return [_parts(v) for v in obj]
    return [type(obj), obj]


@pytest.mark.parametrize("msg", [TELEMETRY, Telemetry(), COMMAND, Heartbeat(Echo(3, 0.5))])
def test_decoded_objects_are_like_constructed_ones(msg: Any) -> None:
    """Decoded messages (built without __init__) equal, hash, print and stay frozen like built ones."""
    decoded: Any = codec.decode_body(MESSAGE_TYPES[type(msg)], codec.encode_body(msg))
    assert decoded == msg and hash(decoded) == hash(msg) and repr(decoded) == repr(msg)
    assert _parts(decoded) == _parts(msg)  # same fields, types and nothing more, all the way down
    with pytest.raises(AttributeError):
        decoded.echo = Echo()
    assert replace(decoded, echo=Echo(1, 0.0)) == replace(msg, echo=Echo(1, 0.0))
