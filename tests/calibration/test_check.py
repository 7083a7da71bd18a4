"""`mas calibrate check`: flat-floor verification passes a right calibration, fails a wrong one
with the fix, and catches swapped left and right."""

import json
import math
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import pytest

from common.recorder import Recorder
from mas.calibrate.synthetic import floor_frame
from mas.calibrate.time_offset import IMU_CHANNEL, LINE_CHANNEL
from mas.cli import main
from mas.inclinometer.mount import Mount
from mas.perception.geometry import Extrinsics, SensorHead
from mas.perception.synthetic import floor_line_rows
from sim.emulators.inclinometer import InclinometerEmulator
from tests.calibration.emulator_thread import EmulatorThread
from tests.calibration.scenes import config_text, true_head
from vehicle.frames import rotation

HEAD = true_head()


def write_frames(directory: Path, head: SensorHead, count: int = 3, **kw: object) -> str:
    rng = np.random.default_rng(0)
    directory.mkdir(parents=True, exist_ok=True)
    for i in range(count):
        img = floor_frame(head, rng, **kw)  # type: ignore[arg-type]
        cv2.imwrite(str(directory / f"f{i}.png"), img)
    return str(directory / "*.png")


def tilted(head: SensorHead, pitch_deg: float) -> SensorHead:
    """The same head with the camera pitched a little more than it really is."""
    r = rotation(0.0, math.radians(pitch_deg)) @ head.extrinsics.r()
    rows = tuple(tuple(float(v) for v in row) for row in r)
    return SensorHead(head.intrinsics, Extrinsics(rows, head.extrinsics.translation_m), head.laser)  # type: ignore[arg-type]


@pytest.fixture
def config(tmp_path: Path) -> Path:
    p = tmp_path / "mas.toml"
    p.write_text(config_text(HEAD))
    return p


def run_check(capsys, *args: str) -> tuple[int, dict[str, Any]]:
    code = main(["calibrate", "check", *args, "--json"])
    return code, json.loads(capsys.readouterr().out)


def test_right_calibration_passes(tmp_path, config, capsys):
    """Frames of a flat level floor through the calibrated head: every figure passes."""
    glob = write_frames(tmp_path / "imgs", HEAD)
    code, out = run_check(
        capsys, "--config", str(config), "--images", glob, "--attitude-deg", "0,0", "--level-floor"
    )
    assert code == 0 and out["ok"]
    assert abs(out["predicted_roll_deg"]) < 0.1 and abs(out["predicted_pitch_deg"]) < 0.1
    assert out["height_rms_mm"] < 2.0
    assert {c["name"] for c in out["checks"]} >= {
        "height_rms",
        "predicted_pitch",
        "inclinometer_level",
    }


def test_a_camera_pitch_error_fails_with_the_fix(tmp_path, config, capsys):
    """The config's camera pitch is 1.5 deg off: the height and predicted pitch fail, exit 1."""
    config.write_text(config_text(tilted(HEAD, 1.5)))
    glob = write_frames(tmp_path / "imgs", HEAD)
    code, out = run_check(
        capsys, "--config", str(config), "--images", glob, "--attitude-deg", "0,0"
    )
    failed = {c["name"]: c for c in out["checks"] if not c["ok"]}
    assert code == 1 and not out["ok"]
    assert "predicted_pitch" in failed and "height_mean" in failed
    assert "mas calibrate extrinsics" in failed["predicted_pitch"]["fix"]
    assert abs(out["height_mean_mm"]) > 10  # the floor seen 2 cm too low


def test_left_object_checks_handedness(tmp_path, config, capsys):
    """A box on the left of the line is seen on the left; in a mirrored image, on the right."""
    box = (0.05, 0.30, 0.04)
    glob = write_frames(tmp_path / "imgs", HEAD, obstacle=box)
    args = ["--config", str(config), "--images", glob, "--attitude-deg", "0,0", "--left-object"]
    code, out = run_check(capsys, *args)
    hand = next(c for c in out["checks"] if c["name"] == "handedness")
    assert code == 0 and hand["ok"] and "left" in hand["value"]
    mirrored = tmp_path / "mirrored"
    mirrored.mkdir()
    for p in sorted((tmp_path / "imgs").glob("*.png")):
        img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
        assert img is not None
        cv2.imwrite(str(mirrored / p.name), img[:, ::-1])
    args[3] = str(mirrored / "*.png")
    code, out = run_check(capsys, *args)
    hand = next(c for c in out["checks"] if c["name"] == "handedness")
    assert code == 1 and not hand["ok"] and "RIGHT" in hand["value"] and "mirrored" in hand["fix"]


def test_recording_and_readable_output(tmp_path, config, capsys):
    """A MAS recording supplies both the lines and the attitude; the table says PASS."""
    rec = tmp_path / "still.mcap"
    rows = floor_line_rows(HEAD)
    with Recorder(rec) as r:
        for k in range(5):
            t = 1.0 + 0.1 * k
            r.write(LINE_CHANNEL, int(t * 1e9), {"t_s": t, "rows": rows.tolist()})
            r.write(IMU_CHANNEL, int(t * 1e9), {"t_s": t, "roll_rad": 0.001, "pitch_rad": -0.002})
    assert main(["calibrate", "check", "--config", str(config), "--recording", str(rec)]) == 0
    out = capsys.readouterr().out
    assert "predicted at D_tr = 0.68 m" in out and "result: PASS" in out
    assert "inclinometer roll +0.06, pitch -0.11 deg" in out


def test_live_inclinometer_on_a_sloped_floor(tmp_path, config, capsys):
    """On a 3 deg slope the prediction follows the live inclinometer; --level-floor then fails."""
    th = EmulatorThread()
    slope = (math.radians(3.0), math.radians(-1.0), 0.0)
    emu = InclinometerEmulator(lambda: slope, mount=Mount(), rate_hz=100)
    th.call(emu.start())
    try:
        glob = write_frames(tmp_path / "imgs", HEAD)
        base = [
            "--config",
            str(config),
            "--images",
            glob,
            "--inclinometer",
            "--port",
            emu.path,
            "--seconds",
            "0.3",
        ]
        code, out = run_check(capsys, *base)
        assert code == 0, out
        assert out["roll_deg"] == pytest.approx(3.0, abs=0.05)
        assert out["predicted_roll_deg"] == pytest.approx(3.0, abs=0.15)
        code, out = run_check(capsys, *base, "--level-floor")
        assert (
            code == 1
            and not next(c for c in out["checks"] if c["name"] == "inclinometer_level")["ok"]
        )
    finally:
        th.call(emu.stop())
        th.close()


def test_no_attitude_source_is_a_usage_error(tmp_path, config, capsys):
    """Frames without any attitude: one line listing the three ways to give it."""
    glob = write_frames(tmp_path / "imgs", HEAD, count=1)
    assert main(["calibrate", "check", "--config", str(config), "--images", glob]) == 2
    err = capsys.readouterr().err
    assert "--inclinometer" in err and "--attitude-deg" in err and err.count("\n") == 1
