"""The keyboard terminal adapter: key-at-a-time input from the controlling terminal.

The terminal is put in cbreak mode (termios: no canonical line buffering, no echo), which gives
every key press, arrow escape sequences included, as soon as it is typed. Output processing and
signal keys stay on: rich's output renders normally, and Ctrl-C still raises SIGINT, which stops
the run the usual way (a Ctrl-C byte arriving anyway is reported as the key ``ctrl-c``).

The saved settings are restored on exit, on an exception (the context manager) and at
interpreter exit (atexit), whichever comes first; restoring twice is harmless. Bytes are read in
the asyncio loop with ``add_reader``: no thread, no blocking read.
"""

from __future__ import annotations

import asyncio
import atexit
import contextlib
import os
import sys
import termios
from collections.abc import Callable
from typing import Any

from common.cli import UsageError

CTRL_C = b"\x03"


class RawTerminal:
    """``with RawTerminal() as term: term.attach(loop, on_bytes)``."""

    def __init__(self, fd: int | None = None) -> None:
        self.fd = sys.stdin.fileno() if fd is None else fd
        self._saved: list[Any] | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self.eof = False

    def __enter__(self) -> RawTerminal:
        if not os.isatty(self.fd):
            raise UsageError(
                "keyboard driving needs a terminal (stdin is not a tty); run it in a terminal, "
                "or use --headless --script SCENARIO"
            )
        self._saved = termios.tcgetattr(self.fd)
        atexit.register(self.restore)
        mode = termios.tcgetattr(self.fd)
        mode[3] &= ~(termios.ICANON | termios.ECHO)  # lflag: key at a time, no echo; ISIG kept
        mode[6][termios.VMIN] = 1
        mode[6][termios.VTIME] = 0
        termios.tcsetattr(self.fd, termios.TCSAFLUSH, mode)
        return self

    def __exit__(self, *exc: object) -> None:
        self.detach()
        self.restore()

    def restore(self) -> None:
        """Put the terminal back as it was (idempotent)."""
        saved, self._saved = self._saved, None
        if saved is not None:
            with contextlib.suppress(termios.error, OSError):
                termios.tcsetattr(self.fd, termios.TCSADRAIN, saved)
            atexit.unregister(self.restore)

    def attach(self, loop: asyncio.AbstractEventLoop, on_bytes: Callable[[bytes], None]) -> None:
        """Call ``on_bytes`` with whatever the terminal delivers, from the loop."""

        def readable() -> None:
            try:
                data = os.read(self.fd, 1024)
            except BlockingIOError:
                return
            except OSError:
                data = b""
            if not data:  # the terminal went away: stop reading (the caller decides what next)
                self.eof = True
                self.detach()
                on_bytes(b"")
                return
            on_bytes(data)

        self._loop = loop
        loop.add_reader(self.fd, readable)

    def detach(self) -> None:
        if self._loop is not None:
            with contextlib.suppress(Exception):
                self._loop.remove_reader(self.fd)
            self._loop = None
