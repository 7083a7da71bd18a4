"""The console around a run: a rich Live display redrawn at each refresh, and the keys.

Keyboard driving goes to the KeyboardInput; the console's own keys are ``q`` (quit: the robot
gets a zero command and stops) and ``r`` (reset a latched joystick e-stop, stick at neutral;
with the keyboard ``r`` is the keyboard's own reset). Log lines are printed above the display
(rich redirects stderr while it is live), so they never tear it.
"""

from __future__ import annotations

import asyncio
import sys
import threading
from typing import IO, Any

import structlog
from rich.console import Console
from rich.live import Live
from rich.text import Text

from rcs.console.terminal import CTRL_C, RawTerminal
from rcs.console.view import render
from rcs.daemon.app import RcsRun, RunResult
from rcs.daemon.operator import JoystickInput, KeyboardInput
from rcs.input.keyboard import decode_keys

log = structlog.get_logger(__name__)


class CurrentStderr:
    """A stream that writes to whatever ``sys.stderr`` is now (rich swaps it while live)."""

    def write(self, s: str) -> int:
        return sys.stderr.write(s)

    def flush(self) -> None:
        sys.stderr.flush()

    def isatty(self) -> bool:
        return sys.__stderr__.isatty() if sys.__stderr__ is not None else False


def on_keys(run: RcsRun, stop: asyncio.Event, data: bytes, now: float) -> list[str]:
    """Handle the bytes the terminal delivered; returns the key names seen."""
    if not data or CTRL_C in data:
        stop.set()  # the terminal is gone or Ctrl-C arrived as a byte: stop driving
        return ["ctrl-c"] if data else []
    op = run.operator
    if isinstance(op, KeyboardInput):
        keys = op.feed(data, now)
    else:
        keys = decode_keys(data)
        if "r" in keys and isinstance(op, JoystickInput):
            op.reset_estop()
    if "q" in keys:
        stop.set()
    return keys


class Painter:
    """Draws the console in its own thread, so the event loop never waits for the terminal.

    Laying a full panel out and writing it costs tens of milliseconds on a busy machine (37 ms
    measured here, against 1.6 ms to build the renderables). The loop builds each frame (a
    consistent snapshot of the run, cheap) and hands it over; the thread draws the newest one,
    dropping frames it had no time for. The loop then only loses the GIL in 5 ms slices, instead
    of the command stream and the RTT measurement stalling for a whole redraw.
    """

    def __init__(self, live: Live) -> None:
        self.live = live
        self._cv = threading.Condition()
        self._next: Any = None
        self._stopped = False
        self.drawn = 0
        self.dropped = 0
        self._thread = threading.Thread(target=self._run, name="rcs-console-painter", daemon=True)
        self._thread.start()

    def submit(self, renderable: Any) -> None:
        with self._cv:
            if self._next is not None:
                self.dropped += 1
            self._next = renderable
            self._cv.notify()

    def close(self) -> None:
        with self._cv:
            self._stopped = True
            self._cv.notify()
        self._thread.join(5.0)

    def _run(self) -> None:
        while True:
            with self._cv:
                while self._next is None and not self._stopped:
                    self._cv.wait()
                if self._next is None:
                    return
                frame, self._next = self._next, None
            try:
                self.live.update(frame, refresh=True)
                self.drawn += 1
            except Exception:  # a broken terminal must not end the run; the log says so
                log.exception("console_draw_failed")


async def run_console(
    run: RcsRun,
    stop: asyncio.Event,
    *,
    duration_s: float | None = None,
    connect_timeout_s: float | None = None,
    file: IO[str] | None = None,
    terminal: bool = True,
) -> RunResult:
    """Drive ``run`` under the live console until stopped (q, Ctrl-C, duration, signal)."""
    loop = asyncio.get_running_loop()
    console = Console(file=file) if file is not None else Console()
    term = RawTerminal() if terminal else None

    def keys(data: bytes) -> None:
        on_keys(run, stop, data, loop.time())

    live_kw: dict[str, Any] = {"auto_refresh": False, "console": console}
    with Live(render(run), redirect_stderr=file is None, **live_kw) as live:
        painter = Painter(live)

        def redraw(r: RcsRun) -> None:
            try:
                view: Any = render(r)
            except Exception as e:  # a display bug must not stop the command stream
                log.exception("console_render_failed")
                view = Text(f"display error ({e}); status: {r.status_line()}", "bold red")
            painter.submit(view)

        try:
            if term is not None:
                with term:
                    term.attach(loop, keys)
                    return await run.run(
                        stop,
                        duration_s=duration_s,
                        connect_timeout_s=connect_timeout_s,
                        on_refresh=redraw,
                    )
            return await run.run(
                stop, duration_s=duration_s, connect_timeout_s=connect_timeout_s, on_refresh=redraw
            )
        finally:
            painter.close()
            live.update(render(run), refresh=True)  # the final state stays on the screen
