"""The operator's input for a run: a scenario's script, the keyboard, or the evdev joystick.

Each gives the daemon the intended command at an instant (``intent(now)``, called right before
every supervisor decision), its alarms, and an async ``run(stop)`` that reads the device until
``stop`` is set. The safety rules live in the pure logic they wrap (rcs.input.joystick,
rcs.input.keyboard, rcs.input.script): nothing moves after a reconnect until the stick is
neutral and the deadman pressed again; the RCS core re-enables the robot only while armed.
"""

from __future__ import annotations

import asyncio
from collections.abc import Sequence
from typing import Protocol

from rcs.input.evdev_device import JoystickSession
from rcs.input.keyboard import Keyboard, decode_keys
from rcs.input.script import OperatorStep, ScriptedOperator
from rcs.supervisor import Intent

_HANDS_OFF = Intent(0.0, 0.0, deadman=False)


class OperatorInput(Protocol):
    kind: str  # "script", "keyboard" or "joystick" (picks the console's re-enable hint)

    def intent(self, now: float) -> Intent: ...

    @property
    def alarms(self) -> tuple[str, ...]: ...

    def started(self, now: float) -> None:
        """The run starts now (the link is up): a script's clock starts here."""

    async def run(self, stop: asyncio.Event) -> None: ...

    def close(self) -> None: ...


class ScriptedInput:
    """A scenario's ``[[operator]]`` steps, timed from the start of the run (hands off before)."""

    kind = "script"

    def __init__(self, steps: Sequence[OperatorStep]) -> None:
        self.script = ScriptedOperator(steps)
        self.start_s: float | None = None
        self.released = False  # the run is ending: hands off

    def started(self, now: float) -> None:
        if self.start_s is None:
            self.start_s = now

    def intent(self, now: float) -> Intent:
        if self.start_s is None or self.released:
            return _HANDS_OFF
        return self.script.intent(now - self.start_s)

    @property
    def alarms(self) -> tuple[str, ...]:
        return ()

    async def run(self, stop: asyncio.Event) -> None:
        await stop.wait()

    def close(self) -> None:
        self.released = True


class KeyboardInput:
    """Keyboard driving (arrows / WASD, space stops, e e-stop, r reset); bytes come from the
    terminal adapter (rcs.console.terminal) through :meth:`feed`."""

    kind = "keyboard"

    def __init__(self, keyboard: Keyboard) -> None:
        self.keyboard = keyboard
        self.released = False

    def feed(self, data: bytes, now: float) -> list[str]:
        """Raw terminal bytes; returns the key names (the console handles its own, like q)."""
        keys = decode_keys(data)
        for k in keys:
            self.keyboard.key(k, now)
        return keys

    def started(self, now: float) -> None:
        pass

    def intent(self, now: float) -> Intent:
        if self.released:
            return _HANDS_OFF
        return self.keyboard.intent(now)

    @property
    def alarms(self) -> tuple[str, ...]:
        return ("estop",) if self.keyboard.estop else ()

    async def run(self, stop: asyncio.Event) -> None:
        await stop.wait()  # the terminal adapter feeds us from the loop's reader callback

    def close(self) -> None:
        self.released = True


class JoystickInput:
    """The evdev joystick and its force feedback (JoystickSession: reconnects after unplugs)."""

    kind = "joystick"

    def __init__(self, session: JoystickSession) -> None:
        self.session = session
        self.released = False

    def started(self, now: float) -> None:
        pass

    def intent(self, now: float) -> Intent:
        if self.released:
            return _HANDS_OFF
        return self.session.joystick.intent()

    @property
    def alarms(self) -> tuple[str, ...]:
        return self.session.joystick.alarms

    def reset_estop(self) -> bool:
        return self.session.joystick.reset_estop()

    async def run(self, stop: asyncio.Event) -> None:
        await self.session.run(stop)

    def close(self) -> None:
        self.released = True
        self.session.close()
