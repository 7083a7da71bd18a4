"""``mas motors``: the read-only commissioning check, against the emulator and a missing port."""

import json
from pathlib import Path

import pytest

from mas.cli import main


def test_emulated_controller_report(capsys: pytest.CaptureFixture[str]) -> None:
    """--emulate --json reports a ready controller, its firmware and zero speed, exit 0."""
    assert main(["motors", "--emulate", "--json", "--log-level", "error"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["state"] == "ready" and "emulator" in got["firmware"]
    assert got["faults"] == [] and got["speeds_rpm"] == [0.0, 0.0]


def test_missing_port_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A port that does not exist exits 2 with one line naming the port and the fix."""
    port = str(tmp_path / "ttyACM9")
    assert main(["motors", "--port", port, "--log-level", "error"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and port in err[0] and "Fix:" in err[0]


def test_inconsistent_watchdog_config(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A ^RWD shorter than the MAS watchdog + 100 ms is reported as a config error, exit 2."""
    cfg = tmp_path / "mas.toml"
    cfg.write_text("[motors]\ncontroller_watchdog_ms = 200\n")
    assert main(["motors", "--config", str(cfg), "--emulate", "--log-level", "error"]) == 2
    assert "controller_watchdog_ms" in capsys.readouterr().err


def test_spin_each_track(capsys: pytest.CaptureFixture[str]) -> None:
    """--spin turns the left then the right track alone (emulator readback), ending at zero."""
    args = ["motors", "--emulate", "--json", "--spin", "150", "--seconds", "0.3"]
    assert main([*args, "--tracks-lifted", "--log-level", "error"]) == 0
    spins = json.loads(capsys.readouterr().out)["spin"]
    assert [(s["track"], s["channel"]) for s in spins] == [("left", 1), ("right", 2)]
    assert spins[0]["measured_rpm"] == [150.0, 0.0] and spins[1]["measured_rpm"] == [0.0, 150.0]


@pytest.mark.parametrize(
    "extra",
    [
        ["--spin", "150"],
        ["--spin", "5000", "--tracks-lifted"],
        ["--spin", "nan", "--tracks-lifted"],
    ],
)
def test_spin_guards(extra: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    """--spin needs --tracks-lifted and a small finite RPM; otherwise exit 2 before connecting."""
    assert main(["motors", "--emulate", *extra]) == 2
    assert "--spin" in capsys.readouterr().err
