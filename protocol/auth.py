"""Authentication: key derivation (HKDF-SHA256), truncated HMAC tags, and the anti-replay window.

Key schedule (all HKDF-SHA256, RFC 5869, built on the standard library's ``hmac``):

    handshake_key = HKDF(ikm=PSK, salt="turnover-guard/v1", info="handshake", 32)
    c2s, s2c      = HKDF(ikm=PSK, salt=client_nonce || server_nonce,
                         info="turnover-guard/v1 session" || session_id (u32 BE), 64) split 32/32

Fresh nonces from both sides make every session's keys new, so a datagram from an earlier session
never verifies under the current keys. The PSK itself never signs a datagram.
"""

from __future__ import annotations

import hashlib
import hmac
import struct
from dataclasses import dataclass

from protocol.errors import RejectReason

PSK_LEN = 32
TAG_LEN = 16  # truncated HMAC-SHA256; the 200-byte cap leaves room for 16
KEY_LEN = 32
_HASH = "sha256"
_SALT_HANDSHAKE = b"turnover-guard/v1"
_INFO_HANDSHAKE = b"handshake"
_INFO_SESSION = b"turnover-guard/v1 session"
_LABEL_SERVER_PROOF = b"server proof"
_LABEL_CLIENT_PROOF = b"client proof"


def hkdf_extract(salt: bytes, ikm: bytes) -> bytes:
    return hmac.digest(salt or bytes(hashlib.sha256().digest_size), ikm, _HASH)


def hkdf_expand(prk: bytes, info: bytes, length: int) -> bytes:
    if not 0 < length <= 255 * 32:
        raise ValueError(f"HKDF length must be 1..{255 * 32}, got {length}")
    out, block = b"", b""
    for i in range(1, -(-length // 32) + 1):
        block = hmac.digest(prk, block + info + bytes([i]), _HASH)
        out += block
    return out[:length]


def hkdf(ikm: bytes, salt: bytes, info: bytes, length: int) -> bytes:
    return hkdf_expand(hkdf_extract(salt, ikm), info, length)


def check_psk(psk: bytes) -> bytes:
    if not isinstance(psk, bytes) or len(psk) != PSK_LEN:
        raise ValueError(f"the pre-shared key must be {PSK_LEN} bytes")
    return psk


def handshake_key(psk: bytes) -> bytes:
    return hkdf(check_psk(psk), _SALT_HANDSHAKE, _INFO_HANDSHAKE, KEY_LEN)


@dataclass(frozen=True, repr=False)
class SessionKeys:
    """One session's keys, one per direction. ``repr`` hides them so they never reach a log."""

    c2s: bytes
    s2c: bytes
    transcript: bytes  # what both proofs cover: the nonces and the session id

    def __repr__(self) -> str:
        return "SessionKeys(<redacted>)"


def session_keys(
    psk: bytes, client_nonce: bytes, server_nonce: bytes, session_id: int
) -> SessionKeys:
    sid = struct.pack(">I", session_id)
    okm = hkdf(check_psk(psk), client_nonce + server_nonce, _INFO_SESSION + sid, 2 * KEY_LEN)
    return SessionKeys(
        c2s=okm[:KEY_LEN], s2c=okm[KEY_LEN:], transcript=client_nonce + server_nonce + sid
    )


def server_proof(keys: SessionKeys) -> bytes:
    """The MAS shows it derived the same session keys from the PSK and both nonces."""
    return hmac.digest(keys.s2c, _LABEL_SERVER_PROOF + keys.transcript, _HASH)[:TAG_LEN]


def client_proof(keys: SessionKeys) -> bytes:
    return hmac.digest(keys.c2s, _LABEL_CLIENT_PROOF + keys.transcript, _HASH)[:TAG_LEN]


def tag(key: bytes, data: bytes) -> bytes:
    return hmac.digest(key, data, _HASH)[:TAG_LEN]


def seal(key: bytes, signed: bytes) -> bytes:
    """``signed`` (header + body) followed by its tag."""
    return signed + hmac.digest(key, signed, _HASH)[:TAG_LEN]


def verify(key: bytes, datagram: bytes) -> bool:
    """True when the datagram's last TAG_LEN bytes are the tag of the rest (constant time)."""
    if len(datagram) < TAG_LEN:
        return False
    expected = hmac.digest(key, datagram[:-TAG_LEN], _HASH)[:TAG_LEN]
    return hmac.compare_digest(expected, datagram[-TAG_LEN:])


class ReplayWindow:
    """Sliding anti-replay window over a strictly increasing 64-bit counter (RFC 6479 style).

    Accepts each counter at most once, in any order, as long as it is within ``size`` of the
    highest one seen. ``check`` before authenticating (cheap rejection), ``commit`` after.
    Counter 0 is never valid (senders start at 1).
    """

    def __init__(self, size: int = 64) -> None:
        if size < 1:
            raise ValueError("replay window size must be >= 1")
        self.size = size
        self.highest = 0
        self._bits = 0  # bit i set: counter (highest - i) seen

    def check(self, counter: int) -> RejectReason | None:
        if counter <= 0:
            return RejectReason.BAD_HEADER
        if counter > self.highest:
            return None
        offset = self.highest - counter
        if offset >= self.size:
            return RejectReason.TOO_OLD
        return RejectReason.REPLAY if (self._bits >> offset) & 1 else None

    def commit(self, counter: int) -> None:
        if counter > self.highest:
            shift = counter - self.highest
            self._bits = ((self._bits << shift) | 1) & ((1 << self.size) - 1)
            self.highest = counter
        else:
            self._bits |= 1 << (self.highest - counter)
