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

import struct
from typing import Final, cast

import msgpack  # type: ignore[import-untyped]

from protocol import auth
from protocol.errors import DecodeError, EncodeError, RejectReason
from protocol.fields import (
    ANGLE_LSB_RAD,
    DISTANCE_LSB_M,
    flag_mask,
    struct_decoder,
    struct_encoder,
    wire_fields,
)
from protocol.messages import MESSAGE_CLASSES, MESSAGE_TYPES, Message, MsgType

VERSION: Final = 1
MAX_DATAGRAM: Final = 200
HEADER: Final = struct.Struct(">BBIQ")
HEADER_LEN: Final = HEADER.size
OVERHEAD: Final = HEADER_LEN + auth.TAG_LEN
MAX_BODY: Final = MAX_DATAGRAM - OVERHEAD
_TYPES: Final = {int(t): t for t in MsgType}

__all__ = [
    "ANGLE_LSB_RAD",
    "DISTANCE_LSB_M",
    "HEADER",
    "HEADER_LEN",
    "MAX_DATAGRAM",
    "VERSION",
    "decode_body",
    "encode_body",
    "encode_datagram",
    "flag_mask",
    "open_datagram",
    "parse_header",
    "wire_fields",
]


def encode_body(msg: Message) -> bytes:
    """The msgpack body of a message. Raises EncodeError for any out-of-range field."""
    cls = type(msg)
    if cls not in MESSAGE_TYPES:
        raise EncodeError(f"{cls.__name__} is not a protocol message")
    values = struct_encoder(cls, cls.__name__)(msg)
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


def _fail(reason: RejectReason, where: str) -> DecodeError:
    return DecodeError(reason, where)


def decode_body(msg_type: MsgType, body: bytes) -> Message:
    """The message in an (already authenticated) body. Raises DecodeError, nothing else."""
    try:
        raw = msgpack.unpackb(body, raw=False, use_list=True, strict_map_key=True)
    except Exception:  # msgpack raises many types (ExtraData, FormatError, StackError, ...)
        raise _fail(RejectReason.MALFORMED, "not msgpack") from None
    cls = MESSAGE_CLASSES[msg_type]
    return cast(Message, struct_decoder(cls, cls.__name__)(raw))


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
    msg_type = _TYPES.get(type_code)
    if msg_type is None:
        raise _fail(RejectReason.UNKNOWN_TYPE, f"type {type_code}")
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
