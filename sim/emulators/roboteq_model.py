"""A byte-exact model of a RoboteQ dual-channel controller's serial side (sans-IO).

``receive(data, now)`` takes the bytes the host sent and returns the bytes the controller sends
back; ``advance(now)`` moves the motors and runs the controller's own serial watchdog. The pty
adapter in sim/emulators/motor_controller.py wires it to a serial port; the virtual-time runner
can call it directly.

Behaviour modelled (RoboteQ user manual; see mas/motors/codec.py):

- Every valid character (printable ASCII, CR) is echoed as it arrives until ``^ECHOF 1``.
- ``\\r`` or ``_`` ends a command. Commands without an answer reply ``+\\r``; queries reply
  ``NAME=value\\r``; anything unknown, malformed or out of range replies ``-\\r``.
- ``!S cc rpm`` closed-loop speed; ``!G cc -1000..1000`` open loop (scaled by MXRPM);
  ``!EX`` emergency stop (power stage off: the motors stop at once and FF bit 16 is set);
  ``!MG`` release. ``?S``, ``?M``, ``?FID``, ``?FF``; ``^``/``~`` for RWD, MAC, MDEC, MXRPM,
  ECHOF.
- The serial watchdog (``^RWD``, default 1000 ms): with no ``!`` command for that long, the
  motor commands drop to zero, the motors ramp down at MDEC, and the trip is flagged
  (``watchdog_tripped``, ``watchdog_trips``). The next ``!`` command resumes normal operation.
- Actual speed follows the command at MAC when speeding up and MDEC when slowing down
  (0.1 RPM/s units; 0 = no ramp).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

DEFAULT_FIRMWARE = "Roboteq v2.1 SBL2360 (turnover-guard emulator)"
_VALID = frozenset(range(0x20, 0x7F)) | {0x0D}


@dataclass
class ChannelState:
    commanded_rpm: float = 0.0
    actual_rpm: float = 0.0
    mac: int = 10000  # 0.1 RPM/s
    mdec: int = 10000
    max_rpm: int = 3000  # MXRPM


@dataclass
class RoboteqModel:
    """The controller's state. All times are seconds on the caller's clock."""

    channels: int = 2
    firmware: str = DEFAULT_FIRMWARE
    echo: bool = True
    watchdog_ms: int = 1000
    fault_flags: int = 0
    estop: bool = False
    silent: bool = False  # fault injection: the controller neither hears nor answers
    motors: list[ChannelState] = field(default_factory=list)
    watchdog_tripped: bool = False
    watchdog_trips: int = 0
    commands_received: int = 0
    rejected: int = 0
    _line: bytearray = field(default_factory=bytearray, repr=False)
    _last_rt: float | None = field(default=None, repr=False)
    _last_advance: float | None = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if not self.motors:
            self.motors = [ChannelState() for _ in range(self.channels)]

    # --- the serial side -------------------------------------------------------------------

    def receive(self, data: bytes, now: float) -> bytes:
        """Bytes from the host -> bytes the controller sends back (echo and replies)."""
        if self.silent:
            return b""
        self.advance(now)
        out = bytearray()
        for byte in data:
            if byte not in _VALID and byte != ord("_"):
                continue  # the controller drops invalid characters without echo
            if self.echo:
                out.append(byte)
            if byte in (0x0D, ord("_")):
                line = self._line.decode("ascii")
                self._line.clear()
                if line.strip():
                    out += self._execute(line.strip(), now)
            elif len(self._line) < 128:
                self._line.append(byte)
        return bytes(out)

    def _execute(self, line: str, now: float) -> bytes:
        self.commands_received += 1
        head, *args = line.split()
        kind, name = head[0], head[1:].upper()
        try:
            if kind == "!":
                reply = self._realtime(name, args, now)
            elif kind == "?":
                reply = self._query(name, args)
            elif kind == "^":
                reply = self._config_write(name, args)
            elif kind == "~":
                reply = self._config_read(name, args)
            else:
                reply = None
        except (ValueError, IndexError):
            reply = None
        if reply is None:
            self.rejected += 1
            return b"-\r"
        return reply.encode("ascii") + b"\r"

    def _index(self, arg: str) -> int:
        n = int(arg)
        if not 1 <= n <= self.channels:
            raise ValueError(f"channel {n}")
        return n - 1

    def _ch(self, arg: str) -> ChannelState:
        return self.motors[self._index(arg)]

    def _realtime(self, name: str, args: list[str], now: float) -> str | None:
        if name == "S" and len(args) == 2:
            ch, rpm = self._ch(args[0]), int(args[1])
            if abs(rpm) > 65535:
                return None
            self._refresh(now)
            ch.commanded_rpm = float(max(-ch.max_rpm, min(ch.max_rpm, rpm)))
            return "+"
        if name == "G" and len(args) == 2:
            ch, level = self._ch(args[0]), int(args[1])
            if abs(level) > 1000:
                return None
            self._refresh(now)
            ch.commanded_rpm = level / 1000.0 * ch.max_rpm
            return "+"
        if name == "EX" and not args:
            self._refresh(now)
            self.estop = True
            self.fault_flags |= 16
            for ch in self.motors:
                ch.commanded_rpm = 0.0
                ch.actual_rpm = 0.0
            return "+"
        if name == "MG" and not args:
            self._refresh(now)
            self.estop = False
            self.fault_flags &= ~16
            return "+"
        return None

    def _refresh(self, now: float) -> None:
        self._last_rt = now
        self.watchdog_tripped = False

    def _query(self, name: str, args: list[str]) -> str | None:
        if name in ("S", "M"):
            values = [
                round(ch.actual_rpm if name == "S" else ch.commanded_rpm) for ch in self.motors
            ]
            if args:
                return f"{name}={values[self._index(args[0])]}"
            return f"{name}=" + ":".join(str(v) for v in values)
        if name == "FID" and not args:
            return f"FID={self.firmware}"
        if name == "FF" and not args:
            return f"FF={self.fault_flags}"
        return None

    def _config_write(self, name: str, args: list[str]) -> str | None:
        if name == "RWD" and len(args) == 1:
            value = int(args[0])
            if not 0 <= value <= 65000:
                return None
            self.watchdog_ms = value
            return "+"
        if name == "ECHOF" and len(args) == 1:
            value = int(args[0])
            if value not in (0, 1):
                return None
            self.echo = value == 0
            return "+"
        if name in ("MAC", "MDEC", "MXRPM") and len(args) == 2:
            ch, value = self._ch(args[0]), int(args[1])
            limit = 65535 if name == "MXRPM" else 500000
            if not 0 <= value <= limit or (name == "MXRPM" and value == 0):
                return None
            setattr(ch, {"MAC": "mac", "MDEC": "mdec", "MXRPM": "max_rpm"}[name], value)
            return "+"
        return None

    def _config_read(self, name: str, args: list[str]) -> str | None:
        if name == "RWD" and not args:
            return f"RWD={self.watchdog_ms}"
        if name == "ECHOF" and not args:
            return f"ECHOF={0 if self.echo else 1}"
        if name in ("MAC", "MDEC", "MXRPM"):
            attr = {"MAC": "mac", "MDEC": "mdec", "MXRPM": "max_rpm"}[name]
            if args:
                return f"{name}={getattr(self._ch(args[0]), attr)}"
            return f"{name}=" + ":".join(str(getattr(ch, attr)) for ch in self.motors)
        return None

    # --- the motor side --------------------------------------------------------------------

    def advance(self, now: float) -> None:
        """Run the watchdog and move the actual speeds towards the commands up to ``now``."""
        last = self._last_advance
        if last is not None and now < last:
            return  # time never runs backwards here
        if (
            self.watchdog_ms > 0
            and self._last_rt is not None
            and not self.watchdog_tripped
            and now - self._last_rt >= self.watchdog_ms / 1000.0
        ):
            # Move with the old commands up to the moment of the trip, then ramp to zero.
            trip_t = self._last_rt + self.watchdog_ms / 1000.0
            if last is not None and trip_t > last:
                self._ramp(trip_t - last)
                last = trip_t
            self.watchdog_tripped = True
            self.watchdog_trips += 1
            for ch in self.motors:
                ch.commanded_rpm = 0.0
        self._ramp(0.0 if last is None else now - last)
        self._last_advance = now

    def _ramp(self, dt: float) -> None:
        for ch in self.motors:
            target = 0.0 if self.estop else ch.commanded_rpm
            slowing = abs(target) < abs(ch.actual_rpm) or target * ch.actual_rpm < 0
            rate = (ch.mdec if slowing else ch.mac) / 10.0
            if rate <= 0:
                ch.actual_rpm = target  # 0 bypasses the ramp
                continue
            step = rate * dt
            if abs(target - ch.actual_rpm) <= step:
                ch.actual_rpm = target
            else:
                ch.actual_rpm += math.copysign(step, target - ch.actual_rpm)

    @property
    def commanded_rpm(self) -> tuple[float, ...]:
        return tuple(ch.commanded_rpm for ch in self.motors)

    @property
    def actual_rpm(self) -> tuple[float, ...]:
        return tuple(ch.actual_rpm for ch in self.motors)
