"""Joystick logic, pure: feed it evdev events, ask it for the intended command.

No evdev import and no I/O: the adapter (rcs/input/evdev_device.py) opens the device, reads
``absinfo`` and events and passes plain numbers here, so every rule is testable.

Rules (DESIGN.md §5, the brief):
- calibration from absinfo: centre (min + max) / 2, half travel (max - min) / 2, the device's flat
  zone (or the configured dead zone, whichever is larger) becomes the matcher's dead zone;
- axis directions from config (raw Y grows when the stick is pulled back, raw X to the right);
- hold-to-drive deadman; a latching e-stop, reset only explicitly and with the stick neutral;
- nothing moves until the stick is neutral and the deadman is pressed (a fresh press): at start,
  after every deadman release, after an e-stop reset and after a reconnect;
- unplug: stop and raise the ``joystick_lost`` alarm until the device is back.
"""

from __future__ import annotations

from dataclasses import dataclass

from rcs.haptics.matcher import DX_FULL, Matcher
from rcs.input.codes import EV_ABS, EV_KEY, EV_SYN, SYN_DROPPED
from rcs.input.config import JoystickConfig
from rcs.supervisor.inputs import Intent


@dataclass(frozen=True)
class AxisRange:
    """The part of evdev's AbsInfo calibration needs (``value`` is the current raw position)."""

    value: int
    min: int
    max: int
    flat: int = 0

    @property
    def centre(self) -> float:
        return 0.5 * (self.min + self.max)

    @property
    def half(self) -> float:
        return 0.5 * (self.max - self.min)

    def normalise(self, raw: float) -> float:
        """Raw position -> [-1, 1] in the device's own direction (no dead zone)."""
        if self.half <= 0:
            return 0.0
        return max(-1.0, min(1.0, (raw - self.centre) / self.half))


class Joystick:
    """The state of one operator joystick across connects, events and unplugs."""

    def __init__(
        self, config: JoystickConfig, v_max_mps: float, v_rev_max_mps: float, omega_max_rad_s: float
    ) -> None:
        self.config = config
        self._scales = (v_max_mps, v_rev_max_mps, omega_max_rad_s)
        self._v_code = config.v_code
        self._w_code = config.omega_code
        self._deadman = config.button("deadman_button")
        self._estop_code = config.button("estop_button")
        self.connected = False
        self.ranges: dict[int, AxisRange] = {}
        self._raw: dict[int, float] = {}
        self._down: set[int] = set()
        self.armed = False  # the operator has re-engaged since the last reason to stop
        self.estop = False
        self.matcher = Matcher.for_vehicle(v_max_mps, v_rev_max_mps, omega_max_rad_s)
        self.events_seen = 0

    # --- what the adapter feeds --------------------------------------------------------------

    def connect(self, ranges: dict[int, AxisRange], buttons_down: set[int]) -> None:
        """The device is (back): calibrate, and require neutral + a fresh deadman press."""
        missing = [c for c in (self._v_code, self._w_code) if c not in ranges]
        if missing:
            raise ValueError(
                f"the joystick has no axis {', '.join(hex(c) for c in missing)}; "
                "set joystick.v_axis / omega_axis to axes it has"
            )
        self.ranges = dict(ranges)
        self._raw = {code: float(r.value) for code, r in ranges.items()}
        self._down = set(buttons_down)
        self.connected = True
        self.armed = False
        dz = self.config.dead_zone
        v_max, v_rev, w_max = self._scales
        self.matcher = Matcher.for_vehicle(
            v_max,
            v_rev,
            w_max,
            expo=self.config.expo,
            dead_zone_v=max(dz, self._flat(self._v_code)),
            dead_zone_omega=max(dz, self._flat(self._w_code)),
        )
        self._arm_without_deadman()

    def disconnect(self) -> None:
        """Unplugged (read failed with ENODEV): stop and alarm until :meth:`connect`."""
        self.connected = False
        self.armed = False
        self._down.clear()

    def event(self, etype: int, code: int, value: int) -> None:
        """One input event."""
        self.events_seen += 1
        if etype == EV_ABS and code in self.ranges:
            self._raw[code] = float(value)
            if not self.armed:
                self._arm_without_deadman()
        elif etype == EV_KEY:
            if value:  # 1 press, 2 autorepeat
                pressed = code not in self._down
                self._down.add(code)
                if pressed:
                    self._on_press(code)
            else:
                self._down.discard(code)
                if code == self._deadman:
                    self.armed = False  # hold-to-drive released
        elif etype == EV_SYN and code == SYN_DROPPED:
            # The kernel dropped events: our picture may be wrong until the adapter resyncs.
            self.armed = False

    def resync(self, values: dict[int, int], buttons_down: set[int]) -> None:
        """After SYN_DROPPED: the adapter re-reads axis values and held keys."""
        for code, v in values.items():
            if code in self.ranges:
                self._raw[code] = float(v)
        self._down = set(buttons_down)

    def reset_estop(self) -> bool:
        """Release a latched e-stop (a deliberate console action); only with the stick neutral."""
        if self.estop and self.neutral():
            self.estop = False
            self.armed = False  # and the deadman must be pressed again
            self._arm_without_deadman()
            return True
        return False

    # --- what the daemon asks ----------------------------------------------------------------

    def positions(self) -> tuple[float, float]:
        """Logical (x_v, x_omega) in [-1, 1]: forward and left positive, no dead zone applied."""
        xv = self._norm(self._v_code)
        xw = self._norm(self._w_code)
        return (-xv if self.config.v_invert else xv), (-xw if self.config.omega_invert else xw)

    def device_dx(self) -> tuple[float, float]:
        """Raw (X, Y) stick position in the device's direction, DX units: for the software spring.

        X is the omega axis and Y the v axis, as in the FF condition array.
        """
        return DX_FULL * self._norm(self._w_code), DX_FULL * self._norm(self._v_code)

    def neutral(self) -> bool:
        xv, xw = self.positions()
        limit = max(self.config.neutral, self.matcher.v.dead_zone, self.matcher.omega.dead_zone)
        return abs(xv) <= limit and abs(xw) <= limit

    def intent(self) -> Intent:
        """The intended command: zero unless connected, armed, deadman held and no e-stop."""
        if not self.connected:
            return Intent(0.0, 0.0, deadman=False, estop=self.estop, input_ok=False)
        held = self._deadman is None or self._deadman in self._down
        if self.estop or not (self.armed and held):
            return Intent(0.0, 0.0, deadman=False, estop=self.estop)
        v, w = self.matcher.command(*self.positions())
        return Intent(v, w, deadman=True)

    @property
    def alarms(self) -> tuple[str, ...]:
        out: list[str] = []
        if not self.connected:
            out.append("joystick_lost")
        if self.estop:
            out.append("estop")
        return tuple(out)

    # --- internals ---------------------------------------------------------------------------

    def _on_press(self, code: int) -> None:
        if code == self._estop_code:
            self.estop = True
            self.armed = False
        elif code == self._deadman and not self.estop and self.neutral():
            self.armed = True

    def _arm_without_deadman(self) -> None:
        """With no deadman configured, returning the stick to neutral is the re-engagement."""
        if self._deadman is None and self.connected and not self.estop and self.neutral():
            self.armed = True

    def _norm(self, code: int) -> float:
        r = self.ranges.get(code)
        return 0.0 if r is None else r.normalise(self._raw.get(code, r.centre))

    def _flat(self, code: int) -> float:
        r = self.ranges[code]
        return 0.0 if r.half <= 0 else min(0.45, r.flat / r.half)
