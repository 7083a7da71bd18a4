"""The evdev adapter: open the joystick, feed its events to the pure logic, drive the FF backend.

python-evdev is imported lazily (inside :func:`open_device` and :func:`find_device`), so the
operator station runs without it (keyboard input) and the tests use a fake device.

One :class:`JoystickSession` owns the device across unplugs: on every (re)connect it calibrates
from ``absinfo``, chooses the FF backend from the device's capabilities (effects belong to the
file descriptor, so they are re-created), and after an unplug it retries every
``joystick.reconnect_s``. Nothing moves after a reconnect until the stick is back at neutral and
the deadman is pressed again (rcs/input/joystick.py).
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
import fcntl
import os
from collections.abc import Callable
from typing import Any, Protocol

import structlog

from common.cli import UsageError
from rcs.haptics.backends import FFDevice, HapticsError, NoForce, choose_backend
from rcs.haptics.config import HapticsConfig
from rcs.haptics.spring import HasBounds, oriented, reflect_decision
from rcs.input.codes import EV_SYN, SYN_DROPPED
from rcs.input.config import JoystickConfig
from rcs.input.joystick import AxisRange, Joystick

log = structlog.get_logger(__name__)

REMEDY = (
    "add your user to the 'input' group (sudo usermod -aG input $USER, then log in again) or "
    "install deploy/99-turnover-guard.rules"
)


class JoystickDevice(FFDevice, Protocol):
    """What the session needs from ``evdev.InputDevice`` (the fake in tests has the same)."""

    fd: int

    def absinfo(self, axis_num: int) -> Any: ...
    def active_keys(self, verbose: bool = False) -> list[int]: ...
    def async_read_loop(self) -> Any: ...
    def close(self) -> None: ...


def is_writable(device: Any) -> bool:
    """True if the device's fd is open read-write (InputDevice silently falls back to read-only)."""
    return bool(fcntl.fcntl(device.fd, fcntl.F_GETFL) & os.O_ACCMODE == os.O_RDWR)


def read_only_reason(path: str) -> str:
    """Why a device opened read-only: its owner, group and mode against who we are."""
    import grp
    import pwd
    import stat

    try:
        st = os.stat(path)
    except OSError as e:
        return f"opened read-only ({e.strerror})"
    try:
        owner = pwd.getpwuid(st.st_uid).pw_name
    except KeyError:
        owner = str(st.st_uid)
    try:
        group = grp.getgrgid(st.st_gid).gr_name
    except KeyError:
        group = str(st.st_gid)
    try:
        user = pwd.getpwuid(os.geteuid()).pw_name
    except KeyError:
        user = str(os.geteuid())
    in_group = st.st_gid == os.getegid() or st.st_gid in os.getgroups()
    return (
        f"opened read-only: {path} is {stat.filemode(st.st_mode)} {owner}:{group} and {user} "
        f"{'is' if in_group else 'is not'} in group {group}"
    )


def open_device(path: str) -> JoystickDevice:
    """Open an event device, turning every failure into a UsageError that says how to fix it."""
    try:
        import evdev
    except ImportError:  # pragma: no cover - evdev is a dependency
        raise UsageError("python-evdev is not installed; run `make setup`") from None
    try:
        dev = evdev.InputDevice(path)
    except FileNotFoundError:
        raise UsageError(
            f"no such input device {path}; check joystick.device (ls -l /dev/input/by-id/)"
        ) from None
    except PermissionError:
        raise UsageError(f"cannot read {path}: permission denied; {REMEDY}") from None
    except OSError as e:
        raise UsageError(f"cannot open {path}: {e.strerror}; check joystick.device") from None
    return dev


def find_device(name: str, directory: str = "/dev/input") -> str:
    """The path of the first event device whose name contains ``name`` (case-insensitive)."""
    import evdev

    if not os.path.isdir(directory):
        raise UsageError(f"{directory} does not exist: no input devices on this machine")
    seen: list[str] = []
    for path in sorted(evdev.list_devices(directory, writable=False)):
        try:
            dev = evdev.InputDevice(path)
        except OSError:
            continue
        try:
            if name.lower() in dev.name.lower():
                return path
            seen.append(f"{dev.name} ({path})")
        finally:
            dev.close()
    listing = "; found: " + ", ".join(seen) if seen else "; none readable (" + REMEDY + ")"
    raise UsageError(f"no input device named like {name!r}{listing}; set joystick.name or .device")


def read_state(dev: JoystickDevice, cfg: JoystickConfig) -> tuple[dict[int, AxisRange], set[int]]:
    """Calibration (absinfo of the configured axes) and the buttons held right now."""
    ranges: dict[int, AxisRange] = {}
    for code in (cfg.v_code, cfg.omega_code):
        try:
            a = dev.absinfo(code)
        except OSError as e:
            if e.errno in (errno.ENODEV, errno.EBADF):
                raise
            continue  # the axis does not exist; Joystick.connect names it
        ranges[code] = AxisRange(int(a.value), int(a.min), int(a.max), int(a.flat))
    return ranges, set(dev.active_keys())


class JoystickSession:
    """The joystick and its force feedback, across unplugs. Call :meth:`apply` with each Decision."""

    def __init__(
        self,
        joystick: Joystick,
        joystick_config: JoystickConfig,
        haptics_config: HapticsConfig,
        *,
        opener: Callable[[str], JoystickDevice] = open_device,
        finder: Callable[[str], str] = find_device,
        on_change: Callable[[], None] | None = None,
    ) -> None:
        self.joystick = joystick
        self.jcfg = joystick_config
        self.hcfg = haptics_config
        self._open = opener
        self._find = finder
        self._on_change = on_change
        self.device: JoystickDevice | None = None
        self.backend: NoForce = NoForce(None, haptics_config)
        self._last_decision: HasBounds | None = None
        self.connects = 0

    def path(self) -> str:
        return self.jcfg.device or self._find(self.jcfg.name)

    def connect(self) -> None:
        """Open, calibrate and set up force feedback; raises UsageError if the device is unusable."""
        dev = self._open(self.path())
        writable = is_writable(dev)
        if not writable and self.hcfg.enabled and self.hcfg.backend != "none":
            log.warning(
                "joystick_read_only",
                device=str(dev.path),
                detail=f"{read_only_reason(str(dev.path))}, so no force feedback: {REMEDY}",
            )
        try:
            ranges, down = read_state(dev, self.jcfg)
            self.joystick.connect(ranges, down)
            backend = choose_backend(dev, self.hcfg, writable=writable)
        except (ValueError, HapticsError) as e:
            dev.close()
            raise UsageError(f"{dev.name} ({dev.path}): {e}") from None
        self.device = dev
        self.backend = backend
        backend.start()
        if self._last_decision is not None:
            self.apply(self._last_decision)
        self.connects += 1
        log.info("joystick_connected", device=str(dev.path), name=dev.name, haptics=backend.kind)

    def apply(self, decision: HasBounds) -> None:
        """Reflect a supervisor decision as force (device orientation, the joystick's matcher)."""
        self._last_decision = decision
        inv_x = self.jcfg.omega_invert if self.hcfg.invert_x is None else self.hcfg.invert_x
        inv_y = self.jcfg.v_invert if self.hcfg.invert_y is None else self.hcfg.invert_y
        springs = reflect_decision(
            self.joystick.matcher,
            decision,
            coeff=self.hcfg.coefficient_dx,
            saturation=self.hcfg.saturation_dx,
            v_deadband=self.hcfg.v_deadband_dx,
        )
        self.backend.apply(oriented(springs, inv_x, inv_y))

    def lost(self) -> None:
        """The device went away: stop, alarm, drop the backend (its effects died with the fd)."""
        self.joystick.disconnect()
        if self.device is not None:
            log.error("joystick_lost", device=str(self.device.path))
            self.backend.close()
            with contextlib.suppress(OSError):
                self.device.close()
        self.device = None
        self.backend = NoForce(None, self.hcfg)
        self._changed()

    async def run(self, stop: asyncio.Event) -> None:
        """Read events until ``stop`` is set, reconnecting after unplugs."""
        while not stop.is_set():
            if self.device is None:
                try:
                    self.connect()
                except UsageError as e:
                    log.warning(
                        "joystick_unavailable", reason=str(e), retry_s=self.jcfg.reconnect_s
                    )
                    await _wait(stop, self.jcfg.reconnect_s)
                    continue
                self._changed()
            reader = asyncio.ensure_future(self._pump())
            stopper = asyncio.ensure_future(stop.wait())
            done, _ = await asyncio.wait({reader, stopper}, return_when=asyncio.FIRST_COMPLETED)
            stopper.cancel()
            if reader not in done:
                reader.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await reader
                return
            error = reader.exception()
            if isinstance(error, OSError):  # ENODEV: unplugged
                self.lost()
                await _wait(stop, self.jcfg.reconnect_s)
            elif error is not None:
                raise error

    async def _pump(self) -> None:
        dev = self.device
        assert dev is not None
        async for ev in dev.async_read_loop():
            self.joystick.event(ev.type, ev.code, ev.value)
            if ev.type == EV_SYN and ev.code == SYN_DROPPED:
                ranges, down = read_state(dev, self.jcfg)
                self.joystick.resync({c: r.value for c, r in ranges.items()}, down)
            self.backend.on_stick(*self.joystick.device_dx())
            self._changed()

    def close(self) -> None:
        """Remove the effects and close the device (on exit)."""
        self.backend.close()
        if self.device is not None:
            self.device.close()
            self.device = None

    def _changed(self) -> None:
        if self._on_change is not None:
            self._on_change()


async def _wait(stop: asyncio.Event, seconds: float) -> None:
    with contextlib.suppress(TimeoutError):
        await asyncio.wait_for(stop.wait(), seconds)
