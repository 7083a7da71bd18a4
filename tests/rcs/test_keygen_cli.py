"""``rcs keygen FILE [--force]``: the key-file contract."""

from __future__ import annotations

import stat
from pathlib import Path

import pytest

from protocol.keys import load_key
from rcs.cli import main


def test_keygen_writes_0600(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`rcs keygen k.key` exits 0, writes a 0600 file that loads, and prints no key material."""
    p = tmp_path / "k.key"
    assert main(["keygen", str(p)]) == 0
    assert stat.S_IMODE(p.stat().st_mode) == 0o600
    key = load_key(p)
    out = capsys.readouterr()
    assert key.hex() not in out.out + out.err
    assert str(p) in out.out


def test_keygen_refuses_existing_then_force(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A second keygen on the same file exits 2 with one line; --force replaces the key."""
    p = tmp_path / "k.key"
    assert main(["keygen", str(p)]) == 0
    first = load_key(p)
    capsys.readouterr()
    assert main(["keygen", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--force" in err
    assert load_key(p) == first
    assert main(["keygen", str(p), "--force"]) == 0
    assert load_key(p) != first
