"""Joystick logic: calibration, directions, deadman, e-stop, unplug and re-arm."""

import math

import pytest

from common.config import ConfigError, from_mapping
from rcs.input.codes import ABS_CODES, BUTTON_CODES, EV_ABS, EV_KEY, EV_SYN, SYN_DROPPED
from rcs.input.config import JoystickConfig
from rcs.input.joystick import AxisRange, Joystick

V_MAX, V_REV, W_MAX = 0.86, 0.43, math.radians(90)
X, Y = ABS_CODES["ABS_X"], ABS_CODES["ABS_Y"]
TRIGGER, THUMB = BUTTON_CODES["BTN_TRIGGER"], BUTTON_CODES["BTN_THUMB"]
RANGES = {X: AxisRange(512, 0, 1023, 16), Y: AxisRange(512, 0, 1023, 16)}


def make(cfg: JoystickConfig | None = None, held: set[int] | None = None) -> Joystick:
    j = Joystick(cfg or JoystickConfig(), V_MAX, V_REV, W_MAX)
    j.connect(dict(RANGES), held or set())
    return j


def press(j: Joystick, code: int, down: bool = True) -> None:
    j.event(EV_KEY, code, 1 if down else 0)
    j.event(EV_SYN, 0, 0)


def stick(j: Joystick, x: int, y: int) -> None:
    j.event(EV_ABS, X, x)
    j.event(EV_ABS, Y, y)
    j.event(EV_SYN, 0, 0)


def armed() -> Joystick:
    j = make()
    press(j, TRIGGER)
    return j


def test_calibration_and_directions():
    """Pushed fully forward (raw Y = min) is v_max; pulled back is -v_rev_max; raw X = max (right) is a right turn."""
    j = armed()
    stick(j, 1023, 0)
    i = j.intent()
    assert i.v_mps == pytest.approx(V_MAX) and i.omega_rad_s == pytest.approx(-W_MAX)
    stick(j, 0, 1023)
    i = j.intent()
    assert i.v_mps == pytest.approx(-V_REV) and i.omega_rad_s == pytest.approx(W_MAX)


def test_dead_zone_from_flat_or_config():
    """The larger of absinfo's flat zone and the configured dead zone is applied and rescaled."""
    j = armed()
    assert j.matcher.v.dead_zone == pytest.approx(0.05)  # config 0.05 > flat 16/511.5
    stick(j, 512 + 20, 512 - 20)  # inside the dead zone
    assert (j.intent().v_mps, j.intent().omega_rad_s) == (0.0, 0.0)
    wide = Joystick(JoystickConfig(), V_MAX, V_REV, W_MAX)
    wide.connect({X: AxisRange(0, -100, 100, 20), Y: AxisRange(0, -100, 100, 20)}, set())
    assert wide.matcher.v.dead_zone == pytest.approx(0.2)
    press(wide, TRIGGER)
    wide.event(EV_ABS, Y, -60)  # 60 % forward: (0.6 - 0.2) / 0.8 = half speed
    assert wide.intent().v_mps == pytest.approx(0.5 * V_MAX)


def test_nothing_moves_until_neutral_and_deadman():
    """At start the stick must be neutral when the deadman is pressed; a press with the stick forward does not arm."""
    j = make()
    stick(j, 512, 100)
    assert j.intent().v_mps == 0.0 and not j.intent().deadman
    press(j, TRIGGER)
    assert j.intent().v_mps == 0.0  # pressed while pushed forward: refused
    press(j, TRIGGER, down=False)
    stick(j, 512, 512)
    press(j, TRIGGER)
    stick(j, 512, 100)
    assert j.intent().v_mps > 0.5 and j.intent().deadman


def test_deadman_held_at_connect_needs_a_fresh_press():
    """A deadman already held when the device appears does not count: release and press again."""
    j = make(held={TRIGGER})
    stick(j, 512, 100)
    assert j.intent().v_mps == 0.0
    stick(j, 512, 512)
    press(j, TRIGGER, down=False)
    press(j, TRIGGER)
    stick(j, 512, 100)
    assert j.intent().v_mps > 0.0


def test_releasing_the_deadman_stops_and_rearms_only_at_neutral():
    """Hold-to-drive: release stops; pressing again with the stick still forward does not restart."""
    j = armed()
    stick(j, 512, 100)
    press(j, TRIGGER, down=False)
    assert j.intent().v_mps == 0.0 and not j.intent().deadman
    press(j, TRIGGER)
    assert j.intent().v_mps == 0.0
    press(j, TRIGGER, down=False)
    stick(j, 512, 512)
    press(j, TRIGGER)
    assert j.armed


def test_estop_latches_until_reset_at_neutral():
    """The e-stop latches through releases; reset works only at neutral and then needs the deadman again."""
    j = armed()
    stick(j, 512, 100)
    press(j, THUMB)
    press(j, THUMB, down=False)
    assert j.intent().estop and j.intent().v_mps == 0.0 and "estop" in j.alarms
    assert not j.reset_estop()  # stick still forward
    stick(j, 512, 512)
    assert j.reset_estop() and not j.intent().estop
    stick(j, 512, 100)
    assert j.intent().v_mps == 0.0  # deadman must be pressed again
    stick(j, 512, 512)
    press(j, TRIGGER, down=False)
    press(j, TRIGGER)
    stick(j, 512, 100)
    assert j.intent().v_mps > 0.0


def test_unplug_stops_with_alarm_and_reconnect_needs_rearming():
    """Unplug: input_ok False and the joystick_lost alarm; after reconnect nothing moves until neutral + deadman."""
    j = armed()
    stick(j, 512, 100)
    j.disconnect()
    i = j.intent()
    assert not i.input_ok and i.v_mps == 0.0 and j.alarms == ("joystick_lost",)
    j.connect({X: AxisRange(512, 0, 1023, 16), Y: AxisRange(100, 0, 1023, 16)}, {TRIGGER})
    assert j.intent().input_ok and j.intent().v_mps == 0.0  # stick forward, deadman still held
    stick(j, 512, 512)
    press(j, TRIGGER, down=False)
    press(j, TRIGGER)
    stick(j, 512, 100)
    assert j.intent().v_mps > 0.0


def test_syn_dropped_disarms():
    """When the kernel drops events the state is uncertain: stop until re-armed."""
    j = armed()
    j.event(EV_SYN, SYN_DROPPED, 0)
    assert not j.armed and j.intent().v_mps == 0.0


def test_without_deadman_neutral_arms():
    """deadman_button = 'none': returning the stick to neutral is the re-engagement."""
    j = make(JoystickConfig(deadman_button="none"))
    stick(j, 512, 100)
    assert j.intent().v_mps > 0.0  # it was neutral at connect
    j.disconnect()
    j.connect({X: AxisRange(512, 0, 1023, 16), Y: AxisRange(100, 0, 1023, 16)}, set())
    assert j.intent().v_mps == 0.0
    stick(j, 512, 512)
    stick(j, 512, 100)
    assert j.intent().v_mps > 0.0


def test_missing_axis_is_a_clear_error():
    """A device without the configured axis is refused with the key to change."""
    j = Joystick(JoystickConfig(), V_MAX, V_REV, W_MAX)
    with pytest.raises(ValueError, match=r"joystick\.v_axis"):
        j.connect({X: RANGES[X]}, set())


def test_device_dx_is_raw_device_direction():
    """device_dx gives (X, Y) raw positions in DX units without inversion (for the software spring)."""
    j = armed()
    stick(j, 1023, 0)
    x, y = j.device_dx()
    assert x == pytest.approx(1e4) and y == pytest.approx(-1e4)


@pytest.mark.parametrize(
    ("data", "key"),
    [
        ({"v_axis": "ABS_FOO"}, "joystick.v_axis"),
        ({"omega_axis": "ABS_Y"}, "joystick.omega_axis"),
        ({"deadman_button": "BTN_NOPE"}, "joystick.deadman_button"),
        ({"dead_zone": 0.7}, "joystick.dead_zone"),
    ],
)
def test_config_errors_name_the_key(data, key):
    """Bad joystick config values are ConfigErrors naming the key."""
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        from_mapping(JoystickConfig, data, source="rcs.toml", prefix="joystick")


def test_codes_match_evdev():
    """Our code tables agree with evdev.ecodes, and raw numbers are accepted."""
    from evdev import ecodes

    for name, code in {**ABS_CODES, **BUTTON_CODES}.items():
        assert getattr(ecodes, name) == code, name
    assert JoystickConfig(deadman_button="0x12c").button("deadman_button") == 0x12C
