"""Keyboard driving for the console when no joystick is present: a pure state machine.

Arrow keys or WASD step the commanded stick position by ``step`` (10 % of full travel by default)
per press, so holding a key ramps up through the terminal's auto-repeat; space stops (both to
zero), x straightens (omega to zero). ``e`` latches the e-stop, ``r`` releases it (only once the
command is back at zero). The command goes through the same matcher as the joystick. The
terminal adapter (with the console) turns bytes into key names with :func:`decode_keys`.

Optional ``idle_timeout_s``: with no key for that long the command returns to zero (a software
deadman for an operator who walks away); 0 turns it off.
"""

from __future__ import annotations

from rcs.haptics.matcher import Matcher
from rcs.supervisor.inputs import Intent

_ACTIONS = {
    "up": "faster",
    "w": "faster",
    "down": "slower",
    "s": "slower",
    "left": "left",
    "a": "left",
    "right": "right",
    "d": "right",
    "space": "stop",
    " ": "stop",
    "x": "straight",
    "e": "estop",
    "r": "reset",
}

_ESCAPES = {b"\x1b[A": "up", b"\x1b[B": "down", b"\x1b[C": "right", b"\x1b[D": "left"}


def decode_keys(data: bytes) -> list[str]:
    """Key names from raw terminal input: ANSI arrows (ESC [ A..D), space and letters."""
    keys: list[str] = []
    i = 0
    while i < len(data):
        seq = data[i : i + 3]
        if seq in _ESCAPES:
            keys.append(_ESCAPES[seq])
            i += 3
            continue
        ch = data[i : i + 1]
        if ch == b" ":
            keys.append("space")
        elif ch.isalpha():
            keys.append(ch.decode().lower())
        i += 1
    return keys


class Keyboard:
    def __init__(self, matcher: Matcher, step: float = 0.1, idle_timeout_s: float = 0.0) -> None:
        if not 0.0 < step <= 1.0:
            raise ValueError(f"step must lie in (0, 1], got {step}")
        self.matcher = matcher
        self.step = step
        self.idle_timeout_s = idle_timeout_s
        self.x_v = 0.0  # logical stick positions, forward / left positive
        self.x_omega = 0.0
        self.estop = False
        self._last_key_s: float | None = None

    def key(self, name: str, now: float = 0.0) -> None:
        """One key press (auto-repeat sends more). Unknown keys are ignored."""
        action = _ACTIONS.get(name.lower())
        if action is None:
            return
        self._last_key_s = now
        if action == "estop":
            self.estop = True
            self.x_v = self.x_omega = 0.0
        elif action == "reset":
            if self.estop and self.x_v == 0.0 and self.x_omega == 0.0:
                self.estop = False
        elif action == "stop":
            self.x_v = self.x_omega = 0.0
        elif action == "straight":
            self.x_omega = 0.0
        elif not self.estop:
            dv = {"faster": self.step, "slower": -self.step}.get(action, 0.0)
            dw = {"left": self.step, "right": -self.step}.get(action, 0.0)
            self.x_v = _snap(max(-1.0, min(1.0, self.x_v + dv)))
            self.x_omega = _snap(max(-1.0, min(1.0, self.x_omega + dw)))

    def intent(self, now: float = 0.0) -> Intent:
        if self.estop:
            return Intent(0.0, 0.0, deadman=False, estop=True)
        idle = (
            self.idle_timeout_s > 0.0
            and self._last_key_s is not None
            and now - self._last_key_s > self.idle_timeout_s
        )
        if idle:
            self.x_v = self.x_omega = 0.0
        v, w = self.matcher.command(self.x_v, self.x_omega)
        return Intent(v, w, deadman=True)


def _snap(x: float) -> float:
    """Remove float drift so that +step then -step lands exactly on zero."""
    return round(x, 9)
