"""Force-feedback backends, chosen from the device's FF capabilities (DESIGN.md §4).

1. ``spring``: one native FF_SPRING effect, updated in place (re-uploaded with the same id) only
   when its packed bytes change. The id ``upload_effect`` returns is always kept: older
   python-evdev did not write it back, and re-uploading with id -1 allocated new slots until
   ENOSPC.
2. ``constant``: a software spring. Eq 30 computed from the live stick position and sent as an
   FF_CONSTANT update at the joystick event rate.
3. ``rumble``: a cue, its strength the force the spring would exert.
4. ``none``: no force (the console shows the cue).

Device set-up: FF gain (``write(EV_FF, FF_GAIN, 0..0xFFFF)``), autocentre off, start the effect
(``write(EV_FF, id, 1)``; replay.length 0 = until stopped) and erase it on close. A device error
(unplug, ENOSPC) disables the backend with one log line; it never propagates to the daemon.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, Literal, Protocol

import structlog

from rcs.haptics.config import HapticsConfig
from rcs.haptics.ffeffect import (
    EV_FF,
    FF_AUTOCENTER,
    FF_CONSTANT,
    FF_GAIN,
    FF_RUMBLE,
    FF_SPRING,
    S16_MAX,
    U16_MAX,
    Effect,
    constant_effect,
    effect_bytes,
    round_half_away,
    rumble_effect,
    spring_effect,
)
from rcs.haptics.matcher import DX_FULL
from rcs.haptics.spring import AxisSprings

log = structlog.get_logger(__name__)


class FFDevice(Protocol):
    """The part of ``evdev.InputDevice`` the backends use."""

    path: Any
    name: str
    ff_effects_count: int

    def capabilities(
        self, verbose: Literal[False] = False, absinfo: bool = True
    ) -> Mapping[int, Sequence[Any]]: ...
    def upload_effect(self, effect: Any) -> int: ...
    def erase_effect(self, ff_id: int) -> None: ...
    def write(self, etype: int, code: int, value: int) -> None: ...


class HapticsError(Exception):
    """A configured backend the device cannot do; the message says what and how to fix."""


class NoForce:
    """Backend 4: no force feedback. The others share its interface."""

    kind = "none"

    def __init__(self, device: FFDevice | None = None, config: HapticsConfig | None = None) -> None:
        self.device = device
        self.config = config or HapticsConfig()
        self.failed: str | None = None  # why the backend stopped working, if it did
        self.springs: AxisSprings | None = None
        self.uploads = 0  # effect uploads sent (for tests and the console)

    def start(self) -> None:
        """Gain and autocentre; the effect itself is uploaded by the first :meth:`apply`."""

    def apply(self, springs: AxisSprings) -> None:
        """New force parameters (device orientation) from the latest supervisor decision."""
        self.springs = springs

    def on_stick(self, x_dx: float, y_dx: float) -> None:
        """The stick moved: raw device positions scaled to DX units (-1e4 .. 1e4)."""

    def close(self) -> None:
        """Stop and erase whatever was uploaded."""

    # --- shared device plumbing --------------------------------------------------------------

    def _setup_device(self) -> None:
        dev = self.device
        if dev is None:
            return
        self._guard(dev.write, EV_FF, FF_GAIN, round_half_away(self.config.gain * U16_MAX))
        if self.config.autocenter_off:
            self._guard(dev.write, EV_FF, FF_AUTOCENTER, 0)

    def _guard(self, fn: Any, *args: Any) -> Any:
        """Call a device method; on an error disable this backend (logged once) and return None.

        Any exception: OSError (unplug, ENOSPC) and evdev's own EvdevError alike; force feedback
        failing must never take the operator station down.
        """
        if self.failed is not None:
            return None
        try:
            return fn(*args)
        except Exception as e:
            self.failed = f"{getattr(fn, '__name__', 'device call')}: {e}"
            log.error(
                "haptics_failed",
                backend=self.kind,
                device=str(getattr(self.device, "path", "?")),
                error=str(e),
            )
            return None


class _Uploader(NoForce):
    """One effect kept in one slot: uploaded when its bytes change, started once."""

    def __init__(self, device: FFDevice | None = None, config: HapticsConfig | None = None) -> None:
        super().__init__(device, config)
        self.effect_id: int | None = None
        self._last: bytes | None = None

    def start(self) -> None:
        self._setup_device()

    def _send(self, effect: Effect) -> None:
        dev = self.device
        if dev is None or self.failed is not None:
            return
        effect.id = -1 if self.effect_id is None else self.effect_id
        if effect_bytes(effect) == self._last:
            return
        new_id = self._guard(dev.upload_effect, effect)
        if new_id is None:
            return
        self.uploads += 1
        first = self.effect_id is None
        self.effect_id = int(
            new_id
        )  # always keep the returned id (old evdev did not write it back)
        effect.id = self.effect_id
        self._last = effect_bytes(effect)  # what an unchanged update would look like
        if first:
            self._guard(dev.write, EV_FF, self.effect_id, 1)

    def close(self) -> None:
        dev = self.device
        if dev is None or self.effect_id is None:
            return
        ff_id, self.effect_id = self.effect_id, None
        failed, self.failed = self.failed, None  # try to clean up even after an error
        self._guard(dev.write, EV_FF, ff_id, 0)
        self._guard(dev.erase_effect, ff_id)
        self.failed = failed or self.failed


class NativeSpring(_Uploader):
    """Backend 1: the device renders eq 30 itself from one FF_SPRING condition effect."""

    kind = "spring"

    def apply(self, springs: AxisSprings) -> None:
        self.springs = springs
        full = S16_MAX if self.config.deadband_scaling == "signed" else U16_MAX
        self._send(spring_effect(springs, deadband_full=full))


class SoftwareSpring(_Uploader):
    """Backend 2: eq 30 from the live stick position, sent as FF_CONSTANT updates."""

    kind = "constant"

    def __init__(self, device: FFDevice | None = None, config: HapticsConfig | None = None) -> None:
        super().__init__(device, config)
        self._stick = (0.0, 0.0)

    def force(self) -> tuple[float, float]:
        """The (x, y) force in DX units the spring exerts at the last stick position."""
        if self.springs is None:
            return 0.0, 0.0
        x, y = self._stick
        return self.springs.x.force(x), self.springs.y.force(y)

    def apply(self, springs: AxisSprings) -> None:
        self.springs = springs
        self._send(constant_effect(*self.force()))

    def on_stick(self, x_dx: float, y_dx: float) -> None:
        self._stick = (x_dx, y_dx)
        if self.springs is not None:
            self._send(constant_effect(*self.force()))


class RumbleCue(SoftwareSpring):
    """Backend 3: rumble as strong as the spring would push (quantised to 1/32 steps)."""

    kind = "rumble"

    def _strength(self) -> float:
        fx, fy = self.force()
        return math.floor(32.0 * min(1.0, math.hypot(fx, fy) / DX_FULL)) / 32.0

    def apply(self, springs: AxisSprings) -> None:
        self.springs = springs
        self._send(rumble_effect(self._strength()))

    def on_stick(self, x_dx: float, y_dx: float) -> None:
        self._stick = (x_dx, y_dx)
        if self.springs is not None:
            self._send(rumble_effect(self._strength()))


Backend = NoForce  # the interface every backend implements

_BY_KIND: dict[str, tuple[type[NoForce], int]] = {
    "spring": (NativeSpring, FF_SPRING),
    "constant": (SoftwareSpring, FF_CONSTANT),
    "rumble": (RumbleCue, FF_RUMBLE),
}


def ff_capabilities(device: FFDevice) -> set[int]:
    """The FF effect types the device supports (``capabilities()[EV_FF]``), empty without slots."""
    if getattr(device, "ff_effects_count", 0) < 1:
        return set()
    codes = device.capabilities(verbose=False, absinfo=False).get(EV_FF, [])
    return {int(c) for c in codes}


def choose_backend(
    device: FFDevice | None, config: HapticsConfig, writable: bool = True
) -> NoForce:
    """The best backend the device and the config allow (see the module doc for the order).

    Raises HapticsError when the config names a backend the device cannot do.
    """
    if device is None or not config.enabled or config.backend == "none":
        return NoForce(device, config)
    caps = ff_capabilities(device) if writable else set()
    if config.backend != "auto":
        cls, code = _BY_KIND[config.backend]
        if code not in caps:
            why = "it is open read-only" if not writable else "it does not support it"
            raise HapticsError(
                f"{device.name} ({device.path}): haptics.backend = '{config.backend}' but {why}; "
                "set haptics.backend = 'auto'"
            )
        return cls(device, config)
    for kind in ("spring", "constant", "rumble"):
        cls, code = _BY_KIND[kind]
        if code in caps:
            return cls(device, config)
    return NoForce(device, config)
