"""Wire encoding: a fixed binary header, a msgpack positional-array body, a truncated HMAC tag.

    offset  size  field
    0       1     version (1)
    1       1     message type (MsgType)
    2       4     session id, u32 big-endian (0 = handshake, authenticated with the handshake key)
    6       8     counter, u64 big-endian (per session and direction, starts at 1; 0 in handshakes)
    14      n     body: msgpack array, fields in dataclass order, floats as float32
    14+n    16    tag: HMAC-SHA256(key, header || body) truncated to 16 bytes

The whole datagram is at most MAX_DATAGRAM (200) bytes: the encoder refuses more, the receiver
drops more. Terrain samples are quantised (1 mm, pi/32767 rad) and packed as a 7-byte record each
(``>hhhB``: distance, roll, pitch, flags) in one msgpack bin, so 8 samples cost 58 bytes.
"""

from __future__ import annotations

import math
import struct
from dataclasses import fields
from functools import cache
from typing import Any, Final, cast

import msgpack  # type: ignore[import-untyped]

from protocol import auth
from protocol.errors import DecodeError, EncodeError, RejectReason
from protocol.messages import (
    ANGLE_LIMIT_RAD,
    DISTANCE_LIMIT_M,
    MESSAGE_CLASSES,
    MESSAGE_TYPES,
    Kind,
    Message,
    MsgType,
    WireSpec,
)
from vehicle.prediction import (
    MAX_SAMPLES,
    SampleFlag,
    TerrainPrediction,
    TerrainSample,
    TerrainStatus,
)

VERSION: Final = 1
MAX_DATAGRAM: Final = 200
HEADER: Final = struct.Struct(">BBIQ")
HEADER_LEN: Final = HEADER.size
OVERHEAD: Final = HEADER_LEN + auth.TAG_LEN
MAX_BODY: Final = MAX_DATAGRAM - OVERHEAD

DISTANCE_LSB_M: Final = 0.001  # must stay 1/1000: see _q_to_m
ANGLE_LSB_RAD: Final = math.pi / 32767
_SAMPLE: Final = struct.Struct(">hhhB")
_D_Q_MAX: Final = round(DISTANCE_LIMIT_M / DISTANCE_LSB_M)
_A_Q_MAX: Final = 32767
_TERRAIN_DIST: Final = WireSpec(Kind.F32, 0.0, DISTANCE_LIMIT_M)
_TERRAIN_STATUS: Final = WireSpec(Kind.ENUM, cls=TerrainStatus)
_TERRAIN_FIELDS: Final = 5  # status, samples, unknown, sensed, behind
_SAMPLE_DIST: Final = WireSpec(Kind.F32, -DISTANCE_LIMIT_M, DISTANCE_LIMIT_M)
_SAMPLE_ANGLE: Final = WireSpec(Kind.F32, -ANGLE_LIMIT_RAD, ANGLE_LIMIT_RAD)


def _f32(x: float) -> float:
    return cast(float, struct.unpack(">f", struct.pack(">f", x))[0])


@cache
def _f32_bounds(lo: float, hi: float) -> tuple[float, float]:
    # float32 rounding is monotonic, so an in-range value always lands within the rounded bounds.
    return _f32(lo), _f32(hi)


_MASKS: dict[type[Any], int] = {}
_FIELDS: dict[type[Any], tuple[tuple[str, WireSpec], ...]] = {}


def flag_mask(cls: type[Any]) -> int:
    """All the defined bits of an IntFlag."""
    m = _MASKS.get(cls)
    if m is None:
        m = 0
        for member in cls:
            m |= int(member)
        _MASKS[cls] = m
    return m


def wire_fields(cls: type[Any]) -> tuple[tuple[str, WireSpec], ...]:
    """The (name, spec) pairs of a wire dataclass, in wire order."""
    f = _FIELDS.get(cls)
    if f is None:
        f = _FIELDS[cls] = tuple((x.name, x.metadata["wire"]) for x in fields(cls))
    return f


# ---------------------------------------------------------------- encode (local misuse raises)


def _enc(spec: WireSpec, v: Any, where: str) -> Any:
    kind = spec.kind
    if kind is Kind.F32:
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise EncodeError(f"{where}: expected a float, got {type(v).__name__}")
        x = float(v)
        if not math.isfinite(x):
            raise EncodeError(f"{where}: {x} is not finite")
        if not spec.lo <= x <= spec.hi:
            raise EncodeError(f"{where}: {x} is outside [{spec.lo:g}, {spec.hi:g}]")
        return x
    if kind is Kind.UINT or kind is Kind.FLAGS:
        if isinstance(v, bool) or not isinstance(v, int):
            raise EncodeError(f"{where}: expected an int, got {type(v).__name__}")
        if not spec.lo <= v <= spec.hi:
            raise EncodeError(f"{where}: {v} is outside [{spec.lo:g}, {spec.hi:g}]")
        if kind is Kind.FLAGS and int(v) & ~flag_mask(cast(type[Any], spec.cls)):
            raise EncodeError(f"{where}: {int(v):#x} has undefined flag bits")
        return int(v)
    if kind is Kind.TIME_US:
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise EncodeError(f"{where}: expected a finite time in seconds, got {v!r}")
        if not spec.lo <= v <= spec.hi:
            raise EncodeError(f"{where}: {v} s is outside [{spec.lo:g}, {spec.hi:g}] s")
        return round(v * 1e6)
    if kind is Kind.ENUM:
        try:
            return int(cast(Any, spec.cls)(v))
        except (ValueError, TypeError):
            raise EncodeError(f"{where}: {v!r} is not a {cast(Any, spec.cls).__name__}") from None
    if kind is Kind.BLOB:
        if not isinstance(v, bytes) or len(v) != spec.size:
            raise EncodeError(f"{where}: expected {spec.size} bytes")
        return v
    if kind is Kind.NESTED:
        if not isinstance(v, cast(type[Any], spec.cls)):
            raise EncodeError(f"{where}: expected a {cast(Any, spec.cls).__name__}")
        return [_enc(s, getattr(v, n), f"{where}.{n}") for n, s in wire_fields(type(v))]
    if kind is Kind.TERRAIN:
        if not isinstance(v, TerrainPrediction):
            raise EncodeError(f"{where}: expected a TerrainPrediction")
        return _enc_terrain(v, where)
    raise AssertionError(kind)  # pragma: no cover


def _enc_terrain(t: TerrainPrediction, where: str) -> list[Any]:
    if len(t.samples) > MAX_SAMPLES:
        raise EncodeError(f"{where}.samples: at most {MAX_SAMPLES}")
    packed = bytearray()
    sample_mask = flag_mask(SampleFlag)
    for i, s in enumerate(t.samples):
        w = f"{where}.samples[{i}]"
        d = _enc(_SAMPLE_DIST, s.distance_m, f"{w}.distance_m")
        r = _enc(_SAMPLE_ANGLE, s.roll_rad, f"{w}.roll_rad")
        p = _enc(_SAMPLE_ANGLE, s.pitch_rad, f"{w}.pitch_rad")
        if int(s.flags) & ~sample_mask or int(s.flags) < 0:
            raise EncodeError(f"{w}.flags: {int(s.flags):#x} has undefined bits")
        packed += _SAMPLE.pack(
            round(d / DISTANCE_LSB_M), round(r / ANGLE_LSB_RAD), round(p / ANGLE_LSB_RAD), s.flags
        )
    return [
        _enc(_TERRAIN_STATUS, t.status, f"{where}.status"),
        bytes(packed),
        _enc(_TERRAIN_DIST, t.unknown_distance_m, f"{where}.unknown_distance_m"),
        _enc(_TERRAIN_DIST, t.sensed_distance_m, f"{where}.sensed_distance_m"),
        _enc(_TERRAIN_DIST, t.known_behind_m, f"{where}.known_behind_m"),
    ]


def encode_body(msg: Message) -> bytes:
    """The msgpack body of a message. Raises EncodeError for any out-of-range field."""
    cls = type(msg)
    if cls not in MESSAGE_TYPES:
        raise EncodeError(f"{cls.__name__} is not a protocol message")
    values = [_enc(s, getattr(msg, n), f"{cls.__name__}.{n}") for n, s in wire_fields(cls)]
    return cast(bytes, msgpack.packb(values, use_single_float=True, use_bin_type=True))


def encode_datagram(msg: Message, session_id: int, counter: int, key: bytes) -> bytes:
    """Header + body + tag. Raises EncodeError for a bad field or a datagram over the cap."""
    if not 0 <= session_id < 2**32 or not 0 <= counter < 2**64:
        raise EncodeError(f"session id {session_id} or counter {counter} out of range")
    body = encode_body(msg)
    header = HEADER.pack(VERSION, MESSAGE_TYPES[type(msg)], session_id, counter)
    datagram = auth.seal(key, header + body)
    if len(datagram) > MAX_DATAGRAM:
        raise EncodeError(
            f"{type(msg).__name__} encodes to {len(datagram)} bytes, over the {MAX_DATAGRAM}-byte cap"
        )
    return datagram


# ---------------------------------------------------------------- decode (never trusts input)


def _fail(reason: RejectReason, where: str) -> DecodeError:
    return DecodeError(reason, where)


def _dec(spec: WireSpec, raw: Any, where: str) -> Any:
    kind = spec.kind
    if kind is Kind.F32:
        if type(raw) is not float:
            raise _fail(RejectReason.MALFORMED, where)
        if not math.isfinite(raw):
            raise _fail(RejectReason.NON_FINITE, where)
        lo, hi = _f32_bounds(spec.lo, spec.hi)
        if not lo <= raw <= hi:
            raise _fail(RejectReason.OUT_OF_RANGE, where)
        # float32(pi) > pi: clamp so a decoded message always satisfies the encoder's ranges.
        return min(max(raw, spec.lo), spec.hi)
    if kind is Kind.UINT or kind is Kind.FLAGS or kind is Kind.TIME_US or kind is Kind.ENUM:
        if type(raw) is not int:
            raise _fail(RejectReason.MALFORMED, where)
        if kind is Kind.TIME_US:
            if not round(spec.lo * 1e6) <= raw <= round(spec.hi * 1e6):
                raise _fail(RejectReason.OUT_OF_RANGE, where)
            return raw / 1e6
        if kind is Kind.ENUM:
            try:
                return cast(Any, spec.cls)(raw)
            except ValueError:
                raise _fail(RejectReason.OUT_OF_RANGE, where) from None
        if not spec.lo <= raw <= spec.hi:
            raise _fail(RejectReason.OUT_OF_RANGE, where)
        if kind is Kind.FLAGS:
            cls = cast(Any, spec.cls)
            if raw & ~flag_mask(cls):
                raise _fail(RejectReason.OUT_OF_RANGE, where)
            return cls(raw)
        return raw
    if kind is Kind.BLOB:
        if type(raw) is not bytes or len(raw) != spec.size:
            raise _fail(RejectReason.MALFORMED, where)
        return raw
    if kind is Kind.NESTED:
        return _dec_struct(cast(type[Any], spec.cls), raw, where)
    if kind is Kind.TERRAIN:
        return _dec_terrain(raw, where)
    raise AssertionError(kind)  # pragma: no cover


def _dec_struct(cls: type[Any], raw: Any, where: str) -> Any:
    specs = wire_fields(cls)
    if type(raw) is not list or len(raw) != len(specs):
        raise _fail(RejectReason.MALFORMED, where)
    return cls(*[_dec(s, v, f"{where}.{n}") for (n, s), v in zip(specs, raw, strict=True)])


def _q_to_m(q: int) -> float:
    return q / 1000.0  # exact for whole metres, unlike q * 0.001


def _q_to_rad(q: int) -> float:
    return max(-ANGLE_LIMIT_RAD, min(ANGLE_LIMIT_RAD, q * ANGLE_LSB_RAD))


def _dec_terrain(raw: Any, where: str) -> TerrainPrediction:
    if type(raw) is not list or len(raw) != _TERRAIN_FIELDS:
        raise _fail(RejectReason.MALFORMED, where)
    status = _dec(_TERRAIN_STATUS, raw[0], f"{where}.status")
    blob = raw[1]
    if (
        type(blob) is not bytes
        or len(blob) % _SAMPLE.size
        or len(blob) > MAX_SAMPLES * _SAMPLE.size
    ):
        raise _fail(RejectReason.MALFORMED, f"{where}.samples")
    sample_mask = flag_mask(SampleFlag)
    samples = []
    for d_q, r_q, p_q, flags in _SAMPLE.iter_unpack(blob):
        if abs(d_q) > _D_Q_MAX or r_q < -_A_Q_MAX or p_q < -_A_Q_MAX or flags & ~sample_mask:
            raise _fail(RejectReason.OUT_OF_RANGE, f"{where}.samples")
        samples.append(
            TerrainSample(_q_to_m(d_q), _q_to_rad(r_q), _q_to_rad(p_q), SampleFlag(flags))
        )
    return TerrainPrediction(
        status=status,
        samples=tuple(samples),
        unknown_distance_m=_dec(_TERRAIN_DIST, raw[2], f"{where}.unknown_distance_m"),
        sensed_distance_m=_dec(_TERRAIN_DIST, raw[3], f"{where}.sensed_distance_m"),
        known_behind_m=_dec(_TERRAIN_DIST, raw[4], f"{where}.known_behind_m"),
    )


def decode_body(msg_type: MsgType, body: bytes) -> Message:
    """The message in an (already authenticated) body. Raises DecodeError, nothing else."""
    try:
        raw = msgpack.unpackb(body, raw=False, use_list=True, strict_map_key=True)
    except Exception:  # msgpack raises many types (ExtraData, FormatError, StackError, ...)
        raise _fail(RejectReason.MALFORMED, "not msgpack") from None
    cls = MESSAGE_CLASSES[msg_type]
    return cast(Message, _dec_struct(cls, raw, cls.__name__))


def parse_header(datagram: bytes) -> tuple[MsgType, int, int]:
    """(type, session id, counter) of a datagram, after the size and version checks."""
    n = len(datagram)
    if n > MAX_DATAGRAM:
        raise _fail(RejectReason.OVERSIZE, f"{n} bytes")
    if n < OVERHEAD:
        raise _fail(RejectReason.TOO_SHORT, f"{n} bytes")
    version, type_code, session_id, counter = HEADER.unpack_from(datagram)
    if version != VERSION:
        raise _fail(RejectReason.BAD_VERSION, f"version {version}")
    try:
        msg_type = MsgType(type_code)
    except ValueError:
        raise _fail(RejectReason.UNKNOWN_TYPE, f"type {type_code}") from None
    return msg_type, session_id, counter


def open_datagram(datagram: bytes, key: bytes) -> tuple[MsgType, int, int, Message]:
    """Check, authenticate and decode one datagram without replay state (tools and tests)."""
    msg_type, session_id, counter = parse_header(datagram)
    if not auth.verify(key, datagram):
        raise _fail(RejectReason.BAD_TAG, "")
    return (
        msg_type,
        session_id,
        counter,
        decode_body(msg_type, datagram[HEADER_LEN : -auth.TAG_LEN]),
    )
