"""SIGINT / SIGTERM as a stop request for the asyncio loop, and a second signal as "now"."""

from __future__ import annotations

import asyncio
import contextlib
import signal
from collections.abc import Callable


class StopSignals:
    """The first SIGINT or SIGTERM sets ``stop``; a second one calls ``on_second`` (e.g. kill
    the MAS child at once) while the orderly teardown goes on."""

    def __init__(
        self,
        loop: asyncio.AbstractEventLoop,
        stop: asyncio.Event,
        on_second: Callable[[], None] | None = None,
    ) -> None:
        self.loop = loop
        self.stop = stop
        self.on_second = on_second
        self.received: list[int] = []
        self._installed: list[int] = []
        for sig in (signal.SIGINT, signal.SIGTERM):
            with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
                loop.add_signal_handler(sig, self._handle, sig)
                self._installed.append(sig)

    def _handle(self, sig: int) -> None:
        self.received.append(sig)
        if len(self.received) > 1 and self.on_second is not None:
            self.on_second()
        self.stop.set()

    @property
    def interrupted(self) -> bool:
        """A Ctrl-C (SIGINT) ended the run."""
        return signal.SIGINT in self.received

    @property
    def terminated(self) -> bool:
        return signal.SIGTERM in self.received

    def close(self) -> None:
        for sig in self._installed:
            with contextlib.suppress(Exception):
                self.loop.remove_signal_handler(sig)
        self._installed.clear()
