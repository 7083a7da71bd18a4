"""Field-level encoding and decoding, compiled once per message class from its WireSpecs.

Each field gets a small closure with a fast path for the common, valid case. Anything unusual
(a NaN, an int where a float belongs, a value out of range, a wrong type) falls through to the
checked slow path, which either returns the same result or raises the precise error: EncodeError
on the way out, DecodeError(reason) on the way in. Both paths enforce the same ranges.

Terrain samples are quantised: distance to 1 mm, roll and pitch to pi/32767 rad, packed as one
7-byte record each (``>hhhB``) in a single msgpack bin.
"""

from __future__ import annotations

import functools
import math
import struct
from collections.abc import Callable
from dataclasses import fields
from functools import cache
from typing import Any, Final, cast

from protocol.errors import DecodeError, EncodeError, RejectReason
from protocol.messages import ANGLE_LIMIT_RAD, DISTANCE_LIMIT_M, Kind, WireSpec
from vehicle.prediction import (
    MAX_SAMPLES,
    SampleFlag,
    TerrainPrediction,
    TerrainSample,
    TerrainStatus,
)

DISTANCE_LSB_M: Final = 0.001  # must stay 1/1000: see _q_to_m
ANGLE_LSB_RAD: Final = math.pi / 32767
SAMPLE: Final = struct.Struct(">hhhB")
_D_Q_MAX: Final = round(DISTANCE_LIMIT_M / DISTANCE_LSB_M)
_A_Q_MAX: Final = 32767
_TERRAIN_FIELDS: Final = 5  # status, samples, unknown, sensed, behind
_TERRAIN_DIST: Final = WireSpec(Kind.F32, 0.0, DISTANCE_LIMIT_M)
_TERRAIN_STATUS: Final = WireSpec(Kind.ENUM, cls=TerrainStatus)
_SAMPLE_DIST: Final = WireSpec(Kind.F32, -DISTANCE_LIMIT_M, DISTANCE_LIMIT_M)
_SAMPLE_ANGLE: Final = WireSpec(Kind.F32, -ANGLE_LIMIT_RAD, ANGLE_LIMIT_RAD)

Encoder = Callable[[Any], Any]
Decoder = Callable[[Any], Any]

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


def _f32(x: float) -> float:
    return cast(float, struct.unpack(">f", struct.pack(">f", x))[0])


@cache
def _f32_bounds(lo: float, hi: float) -> tuple[float, float]:
    # float32 rounding is monotonic, so an in-range value always lands within the rounded bounds.
    return _f32(lo), _f32(hi)


# ---------------------------------------------------------------- slow paths (the reference)


def enc_checked(spec: WireSpec, v: Any, where: str) -> Any:
    """Encode one value or raise EncodeError naming ``where``."""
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
        return struct_encoder(type(v), where)(v)
    if kind is Kind.TERRAIN:
        if not isinstance(v, TerrainPrediction):
            raise EncodeError(f"{where}: expected a TerrainPrediction")
        return _enc_terrain_checked(v, where)
    raise AssertionError(kind)  # pragma: no cover


def _pack_sample(d: float, r: float, p: float, flags: int) -> bytes:
    return SAMPLE.pack(round(d * 1000.0), round(r / ANGLE_LSB_RAD), round(p / ANGLE_LSB_RAD), flags)


def _enc_terrain_checked(t: TerrainPrediction, where: str) -> list[Any]:
    if len(t.samples) > MAX_SAMPLES:
        raise EncodeError(f"{where}.samples: at most {MAX_SAMPLES}")
    packed = bytearray()
    sample_mask = flag_mask(SampleFlag)
    for i, s in enumerate(t.samples):
        w = f"{where}.samples[{i}]"
        d = enc_checked(_SAMPLE_DIST, s.distance_m, f"{w}.distance_m")
        r = enc_checked(_SAMPLE_ANGLE, s.roll_rad, f"{w}.roll_rad")
        p = enc_checked(_SAMPLE_ANGLE, s.pitch_rad, f"{w}.pitch_rad")
        flags: Any = s.flags
        if isinstance(flags, bool) or not isinstance(flags, int) or flags & ~sample_mask:
            raise EncodeError(f"{w}.flags: {flags!r} is not a SampleFlag")
        packed += _pack_sample(d, r, p, int(flags))
    return [
        enc_checked(_TERRAIN_STATUS, t.status, f"{where}.status"),
        bytes(packed),
        enc_checked(_TERRAIN_DIST, t.unknown_distance_m, f"{where}.unknown_distance_m"),
        enc_checked(_TERRAIN_DIST, t.sensed_distance_m, f"{where}.sensed_distance_m"),
        enc_checked(_TERRAIN_DIST, t.known_behind_m, f"{where}.known_behind_m"),
    ]


def _fail(reason: RejectReason, where: str) -> DecodeError:
    return DecodeError(reason, where)


def dec_checked(spec: WireSpec, raw: Any, where: str) -> Any:
    """Decode one value or raise DecodeError with the reason."""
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
        return struct_decoder(cast(type[Any], spec.cls), where)(raw)
    if kind is Kind.TERRAIN:
        return _dec_terrain(raw, where)
    raise AssertionError(kind)  # pragma: no cover


_SAMPLE_FLAGS: Final = tuple(SampleFlag(i) for i in range(flag_mask(SampleFlag) + 1))


def _dec_terrain(raw: Any, where: str) -> TerrainPrediction:
    if type(raw) is not list or len(raw) != _TERRAIN_FIELDS:
        raise _fail(RejectReason.MALFORMED, where)
    status = _dec_status(raw[0])
    blob = raw[1]
    if type(blob) is not bytes or len(blob) % SAMPLE.size or len(blob) > MAX_SAMPLES * SAMPLE.size:
        raise _fail(RejectReason.MALFORMED, f"{where}.samples")
    nflags, lsb, pi, new = len(_SAMPLE_FLAGS), ANGLE_LSB_RAD, ANGLE_LIMIT_RAD, object.__new__
    samples = []
    for d_q, r_q, p_q, flags in SAMPLE.iter_unpack(blob):
        if not (-_D_Q_MAX <= d_q <= _D_Q_MAX and r_q >= -_A_Q_MAX and p_q >= -_A_Q_MAX) or (
            flags >= nflags
        ):
            raise _fail(RejectReason.OUT_OF_RANGE, f"{where}.samples")
        # q * lsb can exceed pi by an ulp only at q = +/-32767: clamp there (re-encodable)
        r = r_q * lsb if -_A_Q_MAX < r_q < _A_Q_MAX else math.copysign(pi, r_q)
        p = p_q * lsb if -_A_Q_MAX < p_q < _A_Q_MAX else math.copysign(pi, p_q)
        # q / 1000.0 is exact for whole metres, unlike q * 0.001
        s = new(TerrainSample)
        s.__dict__.update(
            distance_m=d_q / 1000.0, roll_rad=r, pitch_rad=p, flags=_SAMPLE_FLAGS[flags]
        )
        samples.append(s)
    # at most MAX_SAMPLES (the blob length check above): what TerrainPrediction's check asks
    t = new(TerrainPrediction)
    t.__dict__.update(
        status=status,
        samples=tuple(samples),
        unknown_distance_m=_dec_dist(raw[2]),
        sensed_distance_m=_dec_dist(raw[3]),
        known_behind_m=_dec_dist(raw[4]),
    )
    return t


# ---------------------------------------------------------------- compiled fast paths


def _field_encoder(spec: WireSpec, where: str) -> Encoder:
    kind, cls = spec.kind, spec.cls

    def fallback(v: Any) -> Any:
        return enc_checked(spec, v, where)

    # F32, UINT and TIME_US are inlined by _compile_encoder; here the other kinds
    if kind is Kind.FLAGS:
        notmask = ~flag_mask(cast(type[Any], cls))

        def enc_flags(v: Any) -> Any:
            if v.__class__ is cls:
                i = int(v)  # IntFlag operators are slow; plain int ones are not
                if not i & notmask:
                    return i
            return fallback(v)

        return enc_flags
    if kind is Kind.ENUM:

        def enc_enum(v: Any) -> Any:
            return int(v) if v.__class__ is cls else fallback(v)

        return enc_enum
    if kind is Kind.NESTED:
        inner = struct_encoder(cast(type[Any], cls), where)

        def enc_nested(v: Any) -> Any:
            return inner(v) if v.__class__ is cls else fallback(v)

        return enc_nested
    if kind is Kind.TERRAIN:
        return lambda v: _enc_terrain(v, where)
    return fallback  # BLOB: rare, the checked path is fast enough


_FLAG_TYPES: Final = (SampleFlag, int)


def _enc_terrain(t: Any, where: str) -> list[Any]:
    if t.__class__ is not TerrainPrediction:
        return cast(list[Any], enc_checked(WireSpec(Kind.TERRAIN), t, where))
    pi, dmax, notmask = ANGLE_LIMIT_RAD, DISTANCE_LIMIT_M, ~flag_mask(SampleFlag)
    try:
        parts = []
        for s in t.samples:
            d, r, p, f = s.distance_m, s.roll_rad, s.pitch_rad, s.flags
            if f.__class__ not in _FLAG_TYPES:
                raise ValueError
            fi = int(f)  # IntFlag operators are slow; plain int ones are not
            if not (-dmax <= d <= dmax and -pi <= r <= pi and -pi <= p <= pi) or fi & notmask:
                raise ValueError
            parts.append(_pack_sample(d, r, p, fi))
        u, se, b = t.unknown_distance_m, t.sensed_distance_m, t.known_behind_m
        if (
            len(parts) > MAX_SAMPLES
            or not (0.0 <= u <= dmax and 0.0 <= se <= dmax and 0.0 <= b <= dmax)
            or t.status.__class__ is not TerrainStatus
        ):
            raise ValueError
        return [int(t.status), b"".join(parts), float(u), float(se), float(b)]
    except (ValueError, TypeError, struct.error):
        return _enc_terrain_checked(t, where)  # raises the precise EncodeError


def _field_decoder(spec: WireSpec, where: str) -> Decoder:
    kind, cls = spec.kind, spec.cls

    def fallback(raw: Any) -> Any:
        return dec_checked(spec, raw, where)

    if kind is Kind.F32:
        lo, hi = spec.lo, spec.hi  # inside these the clamp is a no-op

        def dec_f32(raw: Any) -> Any:
            return raw if raw.__class__ is float and lo <= raw <= hi else fallback(raw)

        return dec_f32  # the terrain's distances (UINT and TIME_US: inlined by _compile_decoder)
    if kind is Kind.ENUM or kind is Kind.FLAGS:
        members: dict[int, Any] = {}
        if kind is Kind.ENUM:
            members = {int(m): m for m in cast(Any, cls)}

        def dec_member(raw: Any) -> Any:
            m = members.get(raw) if raw.__class__ is int else None
            if m is None:
                m = fallback(raw)  # raises, or builds a new flag combination
                if len(members) < 4096:
                    members[raw] = m
            return m

        return dec_member
    if kind is Kind.NESTED:
        return struct_decoder(cast(type[Any], cls), where)
    if kind is Kind.TERRAIN:
        return lambda raw: _dec_terrain(raw, where)
    return fallback  # BLOB


_dec_status = _field_decoder(_TERRAIN_STATUS, "Telemetry.terrain.status")
_dec_dist = _field_decoder(_TERRAIN_DIST, "Telemetry.terrain.distance")


_ENCODERS: dict[tuple[type[Any], str], Callable[[Any], list[Any]]] = {}
_DECODERS: dict[tuple[type[Any], str], Callable[[Any], Any]] = {}


def struct_encoder(cls: type[Any], where: str) -> Callable[[Any], list[Any]]:
    """cls instance -> list of wire values (fields in order). Compiled once per (cls, where)."""
    enc = _ENCODERS.get((cls, where))
    if enc is None:
        enc = _ENCODERS[cls, where] = _compile_encoder(cls, where)
    return enc


def struct_decoder(cls: type[Any], where: str) -> Callable[[Any], Any]:
    """List of wire values -> cls instance, or DecodeError. Compiled once per (cls, where)."""
    dec = _DECODERS.get((cls, where))
    if dec is None:
        dec = _DECODERS[cls, where] = _compile_decoder(cls, where)
    return dec


# The compiled coders are generated source, one function per class: the F32 / UINT / TIME_US
# checks inline (the same expressions as the per-field closures above, which stay as the other
# kinds' coders), no per-field call, zip or interim list. Anything unusual takes the same checked
# slow path (enc_checked / dec_checked) with the same ``where``, in field order.


def _compile_encoder(cls: type[Any], where: str) -> Callable[[Any], list[Any]]:
    ns: dict[str, Any] = {}
    out = []
    for i, (name, spec) in enumerate(wire_fields(cls)):
        fw = f"{where}.{name}"
        ns[f"fb{i}"] = functools.partial(enc_checked, spec, where=fw)
        ns[f"lo{i}"], ns[f"hi{i}"] = spec.lo, spec.hi
        v, test = f"obj.{name}", f"lo{i} <= v{i} <= hi{i}"
        if spec.kind is Kind.F32:
            out.append(f"v{i} if (v{i} := {v}).__class__ is float and {test} else fb{i}(v{i})")
        elif spec.kind is Kind.UINT:
            out.append(f"v{i} if (v{i} := {v}).__class__ is int and {test} else fb{i}(v{i})")
        elif spec.kind is Kind.TIME_US:
            out.append(
                f"round(v{i} * 1e6) if (v{i} := {v}).__class__ is float and {test} else fb{i}(v{i})"
            )
        else:
            ns[f"e{i}"] = _field_encoder(spec, fw)
            out.append(f"e{i}({v})")
    src = "def encode(obj):\n    return [\n        " + ",\n        ".join(out) + ",\n    ]\n"
    exec(src, ns)  # source built above from the class's own field specs
    return cast(Callable[[Any], list[Any]], ns["encode"])


def _compile_decoder(cls: type[Any], where: str) -> Callable[[Any], Any]:
    specs = wire_fields(cls)
    n = len(specs)
    ns: dict[str, Any] = {
        "_new": object.__new__,
        "_cls": cls,
        "_fail": _fail,
        "_MALFORMED": RejectReason.MALFORMED,
        "_where": where,
    }
    body = [
        "def decode(raw):",
        f"    if raw.__class__ is not list or len(raw) != {n}:",
        "        raise _fail(_MALFORMED, _where)",
    ]
    if n:
        body.append("    " + "".join(f"v{i}, " for i in range(n)) + "= raw")
    for i, (name, spec) in enumerate(specs):
        fw = f"{where}.{name}"
        ns[f"fb{i}"] = functools.partial(dec_checked, spec, where=fw)
        ns[f"lo{i}"], ns[f"hi{i}"] = spec.lo, spec.hi
        v, test = f"v{i}", f"lo{i} <= v{i} <= hi{i}"
        if spec.kind is Kind.F32:  # inside [lo, hi] dec_checked's clamp is a no-op
            body.append(f"    if {v}.__class__ is not float or not {test}: {v} = fb{i}({v})")
        elif spec.kind is Kind.UINT:
            body.append(f"    if {v}.__class__ is not int or not {test}: {v} = fb{i}({v})")
        elif spec.kind is Kind.TIME_US:
            ns[f"lo{i}"], ns[f"hi{i}"] = round(spec.lo * 1e6), round(spec.hi * 1e6)
            body.append(f"    {v} = {v} / 1e6 if {v}.__class__ is int and {test} else fb{i}({v})")
        else:
            ns[f"d{i}"] = _field_decoder(spec, fw)
            body.append(f"    {v} = d{i}({v})")
    if hasattr(cls, "__post_init__") or hasattr(cls, "__slots__"):
        body.append("    return _cls(" + ", ".join(f"v{i}" for i in range(n)) + ")")
    else:
        # A frozen dataclass's __init__ sets each field through object.__setattr__, a call per
        # field; the values are checked and cls has no __post_init__: fill its dict directly.
        body.append("    obj = _new(_cls)")
        fields_kw = ", ".join(f"{name}=v{i}" for i, (name, _) in enumerate(specs))
        body.append(f"    obj.__dict__.update({fields_kw})")
        body.append("    return obj")
    exec("\n".join(body) + "\n", ns)  # source built above from the field specs
    return cast(Callable[[Any], Any], ns["decode"])
