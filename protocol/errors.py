"""Errors and rejection reasons.

Two kinds of failure, kept apart as in h11 and aioquic:

- local misuse (this program asked for something impossible: a value out of range, a message the
  role may not send) raises :class:`ProtocolUsageError` / :class:`EncodeError`;
- remote misbehaviour (whatever arrives from the network) never raises: the datagram is dropped
  and counted under a :class:`RejectReason`.
"""

from __future__ import annotations

from enum import Enum


class RejectReason(Enum):
    """Why a received datagram was dropped. Values are the keys of ``LinkStats.rejected``."""

    OVERSIZE = "oversize"  # longer than MAX_DATAGRAM
    TOO_SHORT = "too_short"  # shorter than header + tag
    BAD_VERSION = "bad_version"
    UNKNOWN_TYPE = "unknown_type"
    WRONG_DIRECTION = "wrong_direction"  # a type this role never receives
    BAD_HEADER = "bad_header"  # session/counter fields inconsistent with the type
    UNKNOWN_SESSION = "unknown_session"  # no keys for this session (old, expired or forged)
    BAD_TAG = "bad_tag"  # authentication failed
    REPLAY = "replay"  # counter or handshake nonce already seen
    TOO_OLD = "too_old"  # counter below the anti-replay window
    MALFORMED = "malformed"  # authenticated, but not a valid msgpack body of that type
    NON_FINITE = "non_finite"  # NaN or infinity in a float field
    OUT_OF_RANGE = "out_of_range"  # a field outside its wire range
    BAD_PROOF = "bad_proof"  # handshake proof did not verify
    UNEXPECTED = "unexpected"  # valid, but not expected now (e.g. an unsolicited server hello)
    CLOSED = "closed"  # the link was closed locally
    INTERNAL_ERROR = "internal_error"  # a bug in this package; must stay 0 (fuzz tests check)


class DecodeError(Exception):
    """Raised inside the receive path only; the link turns it into a rejection count."""

    def __init__(self, reason: RejectReason, detail: str = "") -> None:
        super().__init__(f"{reason.value}: {detail}" if detail else reason.value)
        self.reason = reason
        self.detail = detail


class ProtocolUsageError(Exception):
    """Local misuse of the protocol API (a bug in the caller, not bad input)."""


class EncodeError(ProtocolUsageError, ValueError):
    """A message that cannot be encoded: a field out of range, non-finite, or over the cap."""
