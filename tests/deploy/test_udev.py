"""deploy/99-turnover-guard.rules: every rule parses and gives the devices the right access."""

import re
import shutil
import subprocess
from pathlib import Path

import pytest

RULES = Path(__file__).resolve().parents[2] / "deploy" / "99-turnover-guard.rules"

MATCH_KEYS = {
    "ACTION",
    "SUBSYSTEM",
    "SUBSYSTEMS",
    "KERNEL",
    "KERNELS",
    "DRIVERS",
    "ATTR",
    "ATTRS",
    "ENV",
}
ASSIGN_KEYS = {"GROUP", "MODE", "OWNER", "SYMLINK", "ENV", "TAG", "RUN"}
TOKEN = re.compile(r'\s*([A-Z]+)(\{[^}]+\})?\s*(==|!=|\+=|-=|:=|=)\s*"([^"]*)"\s*(?:,|$)')


def parse_rule(line: str) -> list[tuple[str, str, str, str]]:
    """A rule line -> (key, {attr}, operator, value) tuples; AssertionError on bad syntax."""
    pos, out = 0, []
    while pos < len(line):
        m = TOKEN.match(line, pos)
        assert m, f"cannot parse at column {pos}: {line[pos:]!r}"
        key, attr, op, value = m.group(1), m.group(2) or "", m.group(3), m.group(4)
        if op in ("==", "!="):
            assert key in MATCH_KEYS, f"{key} is not a match key"
        else:
            assert key in ASSIGN_KEYS, f"{key} cannot be assigned"
        out.append((key, attr, op, value))
        pos = m.end()
    return out


def rules(text: str, include_commented: bool = False) -> list[list[tuple[str, str, str, str]]]:
    parsed = []
    for raw in text.splitlines():
        line = raw.strip()
        if include_commented and re.match(r"#[A-Z]+[{=!]", line):
            line = line[1:]  # a commented-out example rule ('#KEY...' with no space)
        if not line or line.startswith("#"):
            continue
        parsed.append(parse_rule(line))
    return parsed


def test_rules_parse() -> None:
    """Every rule (including the commented examples) parses, matches something and assigns something."""
    all_rules = rules(RULES.read_text(), include_commented=True)
    assert len(all_rules) >= 6
    for rule in all_rules:
        ops = {op for _, _, op, _ in rule}
        assert ops & {"==", "!="} and ops & {"=", "+=", ":="}
        for key, _attr, _op, value in rule:
            if key == "MODE":
                assert re.fullmatch(r"0[0-7]{3}", value)
            if key in ("ATTRS",) and _attr in ("{idVendor}", "{idProduct}"):
                assert re.fullmatch(r"[0-9a-f]{4}", value), (
                    f"USB ids are 4 lower-case hex digits: {value}"
                )


def symlinked(name: str) -> list[dict[str, str]]:
    found = []
    for rule in rules(RULES.read_text()):
        flat = {f"{k}{a}": v for k, a, _op, v in rule}
        if any(k == "SYMLINK" and v == name for k, _a, _op, v in rule):
            found.append(flat)
    return found


def test_roboteq_link() -> None:
    """The RoboteQ's CDC ACM port (20d2:5740) becomes /dev/roboteq for the dialout group."""
    (rule,) = symlinked("roboteq")
    assert rule["SUBSYSTEM"] == "tty" and rule["KERNEL"].startswith("ttyACM")
    assert rule["ATTRS{idVendor}"] == "20d2" and rule["ATTRS{idProduct}"] == "5740"
    assert rule["GROUP"] == "dialout" and rule["MODE"] == "0660"


def test_inclinometer_adapters() -> None:
    """FTDI and Prolific USB-serial adapters (3DM-GX1) and a native-USB MicroStrain (3DM-GX3/4/5)
    become /dev/inclinometer for dialout."""
    links = symlinked("inclinometer")
    found = {(r["ATTRS{idVendor}"], r.get("ATTRS{idProduct}")) for r in links}
    assert found == {("0403", "6001"), ("067b", "2303"), ("199b", None)}
    native = next(r for r in links if r["ATTRS{idVendor}"] == "199b")
    assert native["SUBSYSTEM"] == "tty" and native["KERNEL"].startswith("ttyACM")
    assert all(r["GROUP"] == "dialout" and r["MODE"] == "0660" for r in links)


def test_joystick_read_write_and_camera_group() -> None:
    """Joystick event nodes are read-write for input (FF needs writes); cameras go to video."""
    parsed = [{f"{k}{a}": v for k, a, _op, v in r} for r in rules(RULES.read_text())]
    joy = [r for r in parsed if r.get("ENV{ID_INPUT_JOYSTICK}") == "1" and "MODE" in r]
    assert joy and all(r["GROUP"] == "input" and r["MODE"][2] in "67" for r in joy)
    cam = [r for r in parsed if r.get("SUBSYSTEM") == "video4linux" and "GROUP" in r]
    assert cam and all(r["GROUP"] == "video" for r in cam)
    assert symlinked("turnover-guard/joystick") and symlinked("turnover-guard/camera")


def test_one_rules_file() -> None:
    """deploy/ ships a single udev rules file for every device (one install step)."""
    assert [p.name for p in RULES.parent.glob("*.rules")] == [RULES.name]


def test_parser_rejects_bad_syntax() -> None:
    """The checker itself catches a missing quote and an assignment to a match-only key."""
    with pytest.raises(AssertionError):
        parse_rule('SUBSYSTEM=="tty", MODE="0660')
    with pytest.raises(AssertionError):
        parse_rule('KERNEL="ttyACM0"')


@pytest.mark.skipif(shutil.which("udevadm") is None, reason="udevadm is not installed")
def test_udevadm_verify() -> None:
    """udevadm verify (systemd >= 254) accepts the rules file."""
    help_text = subprocess.run(
        ["udevadm", "--help"], check=False, capture_output=True, text=True
    ).stdout
    if "verify" not in help_text:
        pytest.skip("this udevadm has no verify command")
    proc = subprocess.run(
        ["udevadm", "verify", str(RULES)], check=False, capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
