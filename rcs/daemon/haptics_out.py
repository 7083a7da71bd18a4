"""Force output for a run: the supervisor's springs (eq 30-32), or the link-loss cue.

Every decision is reflected through the joystick session's FF backend (native spring, software
spring, rumble or none, chosen from the device). When the link is lost or terrain packets stop,
the operator gets a haptic cue instead: a strong centring spring on both axes (full coefficient
and saturation, no deadband), which the rumble backend turns into a rumble as soon as the stick
is off centre. The cue ends with the first normal decision.
"""

from __future__ import annotations

from rcs.haptics.matcher import DX_FULL
from rcs.haptics.spring import AxisSprings, SpringParams, oriented
from rcs.input.evdev_device import JoystickSession
from rcs.supervisor import Decision, StopKind

_CUE_STOPS = (StopKind.LINK, StopKind.WATCHDOG)


def centring_cue(strength_dx: float = DX_FULL) -> AxisSprings:
    """Both axes pulled to the centre as hard as the device allows (logical orientation)."""
    s = SpringParams(0.0, 0.0, strength_dx, strength_dx, strength_dx, strength_dx)
    return AxisSprings(s, s)


class HapticsOut:
    """Applies each decision to the joystick's force feedback (no-op without a joystick)."""

    def __init__(self, session: JoystickSession | None) -> None:
        self.session = session
        self.cue_active = False
        self.cues = 0  # link-loss cues started (after the link had worked)
        self._had_link = False

    @property
    def backend_kind(self) -> str:
        if self.session is None:
            return "none (no joystick)"
        b = self.session.backend
        return b.kind if b.failed is None else f"{b.kind} (failed: {b.failed})"

    def apply(self, d: Decision) -> None:
        cue = d.stop in _CUE_STOPS
        if cue and not self.cue_active and self._had_link:
            self.cues += 1  # a loss, not the wait for the first packet
        self._had_link = self._had_link or not cue
        self.cue_active = cue
        s = self.session
        if s is None:
            return  # the console shows the cue
        if cue:
            jc, hc = s.jcfg, s.hcfg
            inv_x = jc.omega_invert if hc.invert_x is None else hc.invert_x
            inv_y = jc.v_invert if hc.invert_y is None else hc.invert_y
            s.backend.apply(oriented(centring_cue(hc.saturation_dx), inv_x, inv_y))
            return
        s.apply(d)
