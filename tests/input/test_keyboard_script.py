"""Keyboard state machine and the scripted operator."""

import math

import pytest

from common.config import ConfigError
from rcs.haptics.matcher import Matcher
from rcs.input.keyboard import Keyboard, decode_keys
from rcs.input.script import OperatorStep, ScriptedOperator, steps_from_toml

M = Matcher.for_vehicle(0.86, 0.43, math.radians(90))


def test_arrows_step_the_command_and_space_stops():
    """Each up press adds 10 % of v_max, left adds 10 % of omega_max; space zeroes both."""
    k = Keyboard(M)
    for _ in range(3):
        k.key("up")
    k.key("a")
    i = k.intent()
    assert i.v_mps == pytest.approx(0.3 * 0.86) and i.omega_rad_s == pytest.approx(math.radians(9))
    k.key("space")
    assert (k.intent().v_mps, k.intent().omega_rad_s) == (0.0, 0.0)


def test_steps_saturate_and_return_exactly_to_zero():
    """Twenty presses stop at full scale; reverse uses v_rev_max; +step then -step is exactly zero."""
    k = Keyboard(M)
    for _ in range(20):
        k.key("s")
    assert k.intent().v_mps == pytest.approx(-0.43)
    k.key("space")
    for name in ("w", "w", "w", "s", "s", "s", "d", "a"):
        k.key(name)
    assert (k.x_v, k.x_omega) == (0.0, 0.0)


def test_estop_latches_and_resets_only_at_zero():
    """e latches the e-stop (command zero); r releases it once the command is zero."""
    k = Keyboard(M)
    k.key("w")
    k.key("e")
    assert k.intent().estop and k.intent().v_mps == 0.0
    k.key("w")  # ignored while latched
    assert k.x_v == 0.0
    k.key("r")
    assert not k.intent().estop


def test_idle_timeout_returns_to_zero():
    """With idle_timeout_s set, no key for that long zeroes the command."""
    k = Keyboard(M, idle_timeout_s=2.0)
    k.key("w", now=10.0)
    assert k.intent(now=11.0).v_mps > 0.0
    assert k.intent(now=12.5).v_mps == 0.0


def test_decode_terminal_bytes():
    """ANSI arrow sequences, space and letters decode to key names."""
    assert decode_keys(b"\x1b[A\x1b[D Wx\x1b[B") == ["up", "left", "space", "w", "x", "down"]


def test_scripted_operator_is_piecewise_constant():
    """The last step at or before t applies; none before the first; deadman false stops."""
    op = ScriptedOperator(
        [OperatorStep(1.0, 0.5, 10.0), OperatorStep(3.0, 0.2, -5.0, deadman=False)]
    )
    assert not op.intent(0.5).deadman and op.intent(0.5).v_mps == 0.0
    i = op.intent(2.0)
    assert i.v_mps == 0.5 and i.omega_rad_s == pytest.approx(math.radians(10.0))
    assert op.intent(1.0).v_mps == 0.5
    assert not op.intent(5.0).deadman and op.intent(5.0).v_mps == 0.0


def test_steps_from_toml_validate_and_name_the_key():
    """[[operator]] tables parse; errors name operator[i].key."""
    steps = steps_from_toml(
        [
            {"t_s": 0.0, "v_mps": 0.86, "omega_dps": 0.0},
            {"t_s": 2, "v_mps": 0, "omega_dps": 5, "deadman": False},
        ]
    )
    assert steps[1] == OperatorStep(2.0, 0.0, 5.0, False)
    bad: list[tuple[list[dict[str, object]], str]] = [
        ([{"t_s": 0, "v_mps": "fast", "omega_dps": 0}], "operator[0].v_mps"),
        ([{"t_s": 0, "v_mps": 0}], "operator[0].omega_dps"),
        (
            [{"t_s": 1, "v_mps": 0, "omega_dps": 0}, {"t_s": 0.5, "v_mps": 0, "omega_dps": 0}],
            "operator[1].t_s",
        ),
        ([{"t_s": 0, "v_mps": 0, "omega_dps": 0, "speed": 1}], "operator[0].speed"),
        ([{"t_s": 0, "v_mps": float("nan"), "omega_dps": 0}], "operator[0].v_mps"),
    ]
    for items, key in bad:
        with pytest.raises(ConfigError, match=key.replace("[", r"\[").replace("]", r"\]")):
            steps_from_toml(items, "scenario.toml")
