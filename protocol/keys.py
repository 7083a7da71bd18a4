"""The pre-shared link key file: create it safely, load it strictly, never show it.

Format: 64 hexadecimal digits (32 bytes) and a newline, as written by ``rcs keygen FILE``. A file
of exactly 32 raw bytes is accepted too (for keys made with ``head -c 32 /dev/urandom``). The file
must be a regular file that neither group nor others can read or write (mode 0600 or 0400).
Errors are :class:`KeyFileError`, a :class:`common.cli.UsageError`: daemons print one line and
exit 2. No message ever contains key material.
"""

from __future__ import annotations

import contextlib
import os
import stat
import string
from pathlib import Path

from common.cli import UsageError

KEY_BYTES = 32
_HEX = frozenset(string.hexdigits.encode())


class KeyFileError(UsageError):
    """A key file that is missing, unreadable, too open, or not a 32-byte key."""


def generate_key_file(path: str | Path, *, force: bool = False) -> Path:
    """Write a fresh random key to ``path`` as hex text, mode 0600.

    Refuses to overwrite an existing file unless ``force``; with ``force`` the new key replaces
    the old one atomically (a reader sees one key or the other, never half).
    """
    p = Path(path)
    if not p.parent.is_dir():
        raise KeyFileError(f"{p}: directory {p.parent} does not exist; create it first")
    data = (os.urandom(KEY_BYTES).hex() + "\n").encode("ascii")
    target = p.with_name(f".{p.name}.{os.getpid()}.tmp") if force else p
    try:
        fd = os.open(target, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC, 0o600)
    except FileExistsError:
        raise KeyFileError(
            f"{target} already exists; refusing to overwrite a key (use --force to replace it)"
        ) from None
    except OSError as e:
        raise KeyFileError(f"cannot create {target}: {e.strerror}") from None
    try:
        os.fchmod(fd, 0o600)  # the umask may have removed bits; set exactly 0600
        os.write(fd, data)
        os.fsync(fd)
    except BaseException:
        os.close(fd)
        with contextlib.suppress(OSError):
            os.unlink(target)
        raise
    os.close(fd)
    if force:
        try:
            os.replace(target, p)
        except OSError as e:
            with contextlib.suppress(OSError):
                os.unlink(target)
            raise KeyFileError(f"cannot replace {p}: {e.strerror}") from None
    return p


def load_key(path: str | Path) -> bytes:
    """The 32-byte key in ``path``, after checking the file's type and permissions."""
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_CLOEXEC)
    except FileNotFoundError:
        raise KeyFileError(f"key file {p} not found; create one with: rcs keygen {p}") from None
    except PermissionError:
        raise KeyFileError(
            f"key file {p}: permission denied; run as the key's owner or fix its ownership"
        ) from None
    except OSError as e:
        raise KeyFileError(f"key file {p}: {e.strerror}") from None
    try:
        st = os.fstat(fd)  # of the opened file, so a swap after the check cannot fool it
        if not stat.S_ISREG(st.st_mode):
            raise KeyFileError(f"key file {p} is not a regular file")
        mode = stat.S_IMODE(st.st_mode)
        if mode & 0o077:
            raise KeyFileError(
                f"key file {p} is accessible by group or others (mode {mode:04o}); "
                f"fix: chmod 600 {p}"
            )
        size = st.st_size
        raw = os.read(fd, 4 * KEY_BYTES + 1)  # enough for hex with whitespace; never the rest
    finally:
        os.close(fd)
    return _parse(raw, size, p)


def _parse(raw: bytes, size: int, p: Path) -> bytes:
    text = raw.strip()
    if len(text) == 2 * KEY_BYTES and set(text) <= _HEX:
        return bytes.fromhex(text.decode("ascii"))
    if len(raw) == KEY_BYTES == size:
        if set(raw) <= _HEX:  # 32 hex digits: a 16-byte key written as hex, too short
            raise KeyFileError(
                f"key file {p} holds 32 hex digits (16 bytes); a link key is 64 hex digits "
                f"(32 bytes): make a new one with: rcs keygen --force {p}"
            )
        return raw
    raise KeyFileError(
        f"key file {p} is not a 32-byte key ({size} bytes; expected 64 hex digits or "
        f"32 raw bytes); make a new one with: rcs keygen --force {p}"
    )
