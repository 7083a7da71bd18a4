"""Key derivation, tags and the anti-replay window."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol import auth
from protocol.errors import RejectReason

PSK = bytes(range(32))


def test_hkdf_rfc5869_case1() -> None:
    """HKDF-SHA256 matches RFC 5869 test case 1 (PRK and OKM)."""
    ikm = bytes.fromhex("0b" * 22)
    salt = bytes.fromhex("000102030405060708090a0b0c")
    info = bytes.fromhex("f0f1f2f3f4f5f6f7f8f9")
    prk = auth.hkdf_extract(salt, ikm)
    assert prk.hex() == "077709362c2e32df0ddc3f0dc47bba6390b6c73bb50f9c3122ec844ad7c2b3e5"
    assert auth.hkdf_expand(prk, info, 42).hex() == (
        "3cb25f25faacd57a90434f64d0362f2a2d2d0a90cf1a5a4c5db02d56ecc4c5bf34007208d5b887185865"
    )


def test_hkdf_rfc5869_case3_empty_salt_and_info() -> None:
    """HKDF-SHA256 matches RFC 5869 test case 3 (zero-length salt and info)."""
    okm = auth.hkdf(bytes.fromhex("0b" * 22), b"", b"", 42)
    assert okm.hex() == (
        "8da4e775a563c18f715f802a063c5a31b8a11f5c5ee1879ec3454e5f3c738d2d9d201395faa4b61a96c8"
    )


def test_session_keys_fresh_per_nonce_and_direction() -> None:
    """Keys differ per direction, per client nonce, per server nonce and per session id."""
    base = auth.session_keys(PSK, b"c" * 16, b"s" * 16, 1)
    assert base.c2s != base.s2c
    assert len(base.c2s) == len(base.s2c) == 32
    others = [
        auth.session_keys(PSK, b"C" * 16, b"s" * 16, 1),
        auth.session_keys(PSK, b"c" * 16, b"S" * 16, 1),
        auth.session_keys(PSK, b"c" * 16, b"s" * 16, 2),
        auth.session_keys(bytes(32), b"c" * 16, b"s" * 16, 1),
    ]
    for o in others:
        assert {o.c2s, o.s2c}.isdisjoint({base.c2s, base.s2c})
    assert auth.session_keys(PSK, b"c" * 16, b"s" * 16, 1).c2s == base.c2s  # deterministic
    assert auth.handshake_key(PSK) not in (base.c2s, base.s2c, PSK)


def test_keys_never_in_repr() -> None:
    """SessionKeys' repr shows no key material, so logging one leaks nothing."""
    keys = auth.session_keys(PSK, b"c" * 16, b"s" * 16, 1)
    assert keys.c2s.hex() not in repr(keys) and "redacted" in repr(keys)


@pytest.mark.parametrize("bad", [b"", b"x" * 31, b"x" * 33, "x" * 32])
def test_psk_length_checked(bad: object) -> None:
    """A PSK that is not exactly 32 bytes is refused."""
    with pytest.raises(ValueError, match="32 bytes"):
        auth.handshake_key(bad)  # type: ignore[arg-type]


def test_proofs_bind_direction() -> None:
    """The server's and the client's proofs differ and both depend on the session keys."""
    k1 = auth.session_keys(PSK, b"c" * 16, b"s" * 16, 1)
    k2 = auth.session_keys(PSK, b"c" * 16, b"t" * 16, 1)
    assert auth.server_proof(k1) != auth.client_proof(k1)
    assert auth.server_proof(k1) != auth.server_proof(k2)
    assert len(auth.server_proof(k1)) == auth.TAG_LEN == 16


def test_seal_verify() -> None:
    """A sealed datagram verifies with its key only, and not when truncated or extended."""
    d = auth.seal(PSK, b"header and body")
    assert len(d) == len(b"header and body") + 16
    assert auth.verify(PSK, d)
    assert not auth.verify(bytes(32), d)
    assert not auth.verify(PSK, d[:-1])
    assert not auth.verify(PSK, d + b"\x00")
    assert not auth.verify(PSK, b"short")


@pytest.mark.parametrize(
    ("counters", "expected"),
    [
        ([1, 2, 3], [None, None, None]),
        ([1, 1], [None, RejectReason.REPLAY]),
        ([5, 3, 4, 3], [None, None, None, RejectReason.REPLAY]),
        ([100, 37], [None, None]),  # 63 behind: inside a 64-window
        ([100, 36], [None, RejectReason.TOO_OLD]),  # 64 behind: outside
        ([1, 1000, 999, 1], [None, None, None, RejectReason.TOO_OLD]),
        ([0], [RejectReason.BAD_HEADER]),
        ([2**64 - 1, 2**64 - 1], [None, RejectReason.REPLAY]),
    ],
)
def test_replay_window_table(counters: list[int], expected: list[RejectReason | None]) -> None:
    """The window accepts each counter once, tolerates reordering within 64, rejects older."""
    w = auth.ReplayWindow(64)
    got = []
    for c in counters:
        r = w.check(c)
        if r is None:
            w.commit(c)
        got.append(r)
    assert got == expected


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(1, 300), max_size=200), st.integers(1, 80))
def test_replay_window_accepts_each_counter_at_most_once(counters: list[int], size: int) -> None:
    """Whatever the order, no counter is accepted twice, and a new highest is always accepted."""
    w = auth.ReplayWindow(size)
    accepted: set[int] = set()
    for c in counters:
        new_high = c > w.highest
        if w.check(c) is None:
            assert c not in accepted
            accepted.add(c)
            w.commit(c)
        else:
            assert not new_high
