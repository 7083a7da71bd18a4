"""Key files: created 0600 with O_EXCL, loaded only when private, never echoed."""

from __future__ import annotations

import os
import stat
from pathlib import Path

import pytest

from common.cli import UsageError
from protocol.keys import KeyFileError, generate_key_file, load_key


def mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


def test_generate_writes_0600_hex(tmp_path: Path) -> None:
    """A generated key file is mode 0600, 64 hex digits plus newline, and loads to 32 bytes."""
    p = generate_key_file(tmp_path / "link.key")
    assert mode(p) == 0o600
    text = p.read_text()
    assert len(text) == 65 and text.endswith("\n")
    assert load_key(p) == bytes.fromhex(text.strip())


def test_generate_ignores_permissive_umask(tmp_path: Path) -> None:
    """Even with umask 000 the key file is created 0600, never group/world-readable."""
    old = os.umask(0)
    try:
        p = generate_key_file(tmp_path / "k")
    finally:
        os.umask(old)
    assert mode(p) == 0o600


def test_generate_refuses_overwrite(tmp_path: Path) -> None:
    """An existing file is not overwritten without force, and keeps its key."""
    p = generate_key_file(tmp_path / "k")
    before = p.read_bytes()
    with pytest.raises(KeyFileError, match=r"already exists.*--force"):
        generate_key_file(p)
    assert p.read_bytes() == before


def test_generate_force_replaces(tmp_path: Path) -> None:
    """With force a new key replaces the old one, still 0600, and no temp file is left behind."""
    p = generate_key_file(tmp_path / "k")
    before = p.read_bytes()
    generate_key_file(p, force=True)
    assert p.read_bytes() != before
    assert mode(p) == 0o600
    assert sorted(x.name for x in tmp_path.iterdir()) == ["k"]


def test_generate_missing_directory(tmp_path: Path) -> None:
    """A key path in a missing directory is a one-line usage error."""
    with pytest.raises(KeyFileError, match="does not exist"):
        generate_key_file(tmp_path / "nope" / "k")


@pytest.mark.parametrize("bad_mode", [0o640, 0o644, 0o604, 0o660, 0o606])
def test_load_refuses_open_modes(tmp_path: Path, bad_mode: int) -> None:
    """Group- or world-accessible key files are refused, with the exact chmod fix."""
    p = generate_key_file(tmp_path / "k")
    p.chmod(bad_mode)
    with pytest.raises(KeyFileError) as info:
        load_key(p)
    assert f"chmod 600 {p}" in str(info.value)
    assert f"{bad_mode:04o}" in str(info.value)


def test_load_accepts_0400(tmp_path: Path) -> None:
    """A read-only owner key file (0400) is private enough."""
    p = generate_key_file(tmp_path / "k")
    p.chmod(0o400)
    assert len(load_key(p)) == 32


def test_load_raw_32_bytes(tmp_path: Path) -> None:
    """A file of exactly 32 raw bytes is a valid key."""
    p = tmp_path / "raw"
    raw = bytes(range(200, 232))
    p.write_bytes(raw)
    p.chmod(0o600)
    assert load_key(p) == raw


@pytest.mark.parametrize(
    ("content", "fragment"),
    [
        (b"ab" * 16, "16 bytes"),  # 32 hex digits
        (b"ab" * 31 + b"\n", "not a 32-byte key"),
        (b"zz" * 32 + b"\n", "not a 32-byte key"),
        (b"", "not a 32-byte key"),
        (b"x" * 500, "not a 32-byte key"),
    ],
)
def test_load_refuses_wrong_length(tmp_path: Path, content: bytes, fragment: str) -> None:
    """Anything but 64 hex digits or 32 raw bytes is refused, without echoing the content."""
    p = tmp_path / "k"
    p.write_bytes(content)
    p.chmod(0o600)
    with pytest.raises(KeyFileError, match=fragment) as info:
        load_key(p)
    if content:
        assert content.decode("latin-1").strip()[:8] not in str(info.value)


def test_load_missing_says_how_to_create(tmp_path: Path) -> None:
    """A missing key file names the keygen command that creates it."""
    with pytest.raises(KeyFileError, match="rcs keygen"):
        load_key(tmp_path / "absent.key")


def test_load_directory_refused(tmp_path: Path) -> None:
    """A directory is not a key file."""
    d = tmp_path / "dir"
    d.mkdir(mode=0o700)
    with pytest.raises(KeyFileError, match="not a regular file"):
        load_key(d)


def test_errors_are_usage_errors_and_never_contain_the_key(tmp_path: Path) -> None:
    """KeyFileError is a UsageError (exit 2, one line) and no message shows key material."""
    p = generate_key_file(tmp_path / "k")
    key_hex = p.read_text().strip()
    p.chmod(0o644)
    with pytest.raises(UsageError) as info:
        load_key(p)
    assert key_hex not in str(info.value) and key_hex[:16] not in str(info.value)
    assert "\n" not in str(info.value)
