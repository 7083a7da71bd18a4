"""`mas calibrate level`: the inclinometer mount and zero offsets from readings in known poses,
in pure maths and end to end against the byte-exact emulator on ptys."""

import math
from pathlib import Path

import numpy as np
import pytest

from mas.calibrate.level import LevelError, PoseReading, calibrate_level, reduce_pose
from mas.cli import main
from mas.config import load_mas_config
from mas.inclinometer.attitude import DeviceAttitude
from mas.inclinometer.mount import Mount, MountConfig
from sim.emulators.inclinometer import InclinometerEmulator
from tests.calibration.emulator_thread import EmulatorThread
from tests.calibration.poses import (
    TRUE_MOUNT,
    calibration_poses,
    device_reading,
    euler,
    floor_pose,
)
from vehicle.frames import FloatArray, rotation

D = math.radians


def noisy_samples(
    mount: MountConfig,
    r_wb: FloatArray,
    rng: np.random.Generator,
    n: int = 200,
    noise_deg: float = 0.02,
) -> list[DeviceAttitude]:
    a = device_reading(mount, r_wb)
    return [
        DeviceAttitude(
            a.roll_rad + D(rng.normal(0, noise_deg)),
            a.pitch_rad + D(rng.normal(0, noise_deg)),
            a.yaw_rad,
        )
        for _ in range(n)
    ]


def readings_for(
    mount: MountConfig,
    poses: dict[str, FloatArray],
    seed: int = 0,
    names: list[str] | None = None,
) -> dict[str, PoseReading]:
    rng = np.random.default_rng(seed)
    names = names or list(poses)
    return {k: reduce_pose(k, noisy_samples(mount, poses[k], rng)) for k in names}


def body_error_deg(cal: MountConfig, truth: MountConfig, r_wb: FloatArray) -> float:
    """How far the calibrated mapping reads from the true attitude of a body at r_wb."""
    roll, pitch = Mount(cal).to_body(device_reading(truth, r_wb))
    t_roll, t_pitch, _ = euler(r_wb)
    return math.degrees(max(abs(roll - t_roll), abs(pitch - t_pitch)))


TEST_ATTITUDES = [
    rotation(D(r), D(p), D(y)) for r, p, y in [(0, 0, 0), (10, 0, 40), (0, -10, -70), (-8, 6, 120)]
]


def test_four_poses_recover_mount_and_bias_on_a_sloped_floor():
    """Mount rotation, bias and axes come out so that any attitude reads true within 0.05 deg."""
    result = calibrate_level(
        readings_for(TRUE_MOUNT, calibration_poses()), MountConfig(yaw_deg=180)
    )
    assert result.yaw_source == "nose-up" and result.handedness_checked
    for r_wb in TEST_ATTITUDES:
        assert body_error_deg(result.mount, TRUE_MOUNT, r_wb) < 0.05
    # the floor's slope is measured and kept out of the result
    t_roll, t_pitch, _ = euler(floor_pose())
    assert result.floor_roll_deg == pytest.approx(math.degrees(t_roll), abs=0.05)
    assert result.floor_pitch_deg == pytest.approx(math.degrees(t_pitch), abs=0.05)
    assert result.mount.roll_offset_deg == 0 and result.mount.pitch_offset_deg == 0


def test_pure_mount_rotation_is_recovered_angle_for_angle():
    """Without a bias the mount angles themselves are recovered within 0.03 deg."""
    truth = MountConfig(roll_deg=2.0, pitch_deg=-1.0, yaw_deg=-90.0)
    result = calibrate_level(
        readings_for(truth, calibration_poses(), seed=1),
        MountConfig(yaw_deg=-90),
    )
    m = result.mount
    assert m.roll_deg == pytest.approx(2.0, abs=0.03)
    assert m.pitch_deg == pytest.approx(-1.0, abs=0.03)
    assert m.yaw_deg == pytest.approx(-90.0, abs=0.05)


def test_two_poses_separate_bias_from_slope_and_keep_the_configured_yaw():
    """Level + turned alone remove the slope's effect; yaw comes from the config."""
    result = calibrate_level(
        readings_for(TRUE_MOUNT, calibration_poses(), names=["level", "turned"]),
        MountConfig(yaw_deg=180),
    )
    assert result.yaw_source == "config" and not result.handedness_checked
    assert any("yaw is kept" in n for n in result.notes)
    for r_wb in TEST_ATTITUDES:
        assert body_error_deg(result.mount, TRUE_MOUNT, r_wb) < 0.05
    # a naive zero (the level reading taken as the offset) would be off by the floor slope
    naive = Mount(MountConfig(yaw_deg=180)).to_body(device_reading(TRUE_MOUNT, floor_pose()))
    assert math.degrees(max(abs(naive[0]), abs(naive[1]))) > 0.5


def test_a_reversed_device_is_refused_not_accepted():
    """The config says forward but the device faces backwards: nose-up shows it; refused."""
    with pytest.raises(LevelError, match="differ by 180 deg"):
        calibrate_level(readings_for(TRUE_MOUNT, calibration_poses()), MountConfig(yaw_deg=0))
    ok = calibrate_level(
        readings_for(TRUE_MOUNT, calibration_poses()),
        MountConfig(yaw_deg=0),
        allow_axis_change=True,
    )
    assert abs(abs(ok.mount.yaw_deg) - 180) < 0.1


def test_a_swapped_axis_is_refused():
    """A device turned 90 deg (its X axis to the left) against a config saying 0 is refused."""
    truth = MountConfig(yaw_deg=90)
    with pytest.raises(LevelError, match="differ by 90 deg"):
        calibrate_level(readings_for(truth, calibration_poses()), MountConfig())


def test_a_mirrored_device_is_detected():
    """A device whose roll output has the wrong sign (a mirrored frame) fails left-up."""
    poses = calibration_poses()
    rng = np.random.default_rng(3)
    readings = {}
    for name, r_wb in poses.items():
        samples = [
            DeviceAttitude(-a.roll_rad, a.pitch_rad, a.yaw_rad)
            for a in noisy_samples(MountConfig(), r_wb, rng)
        ]
        readings[name] = reduce_pose(name, samples)
    with pytest.raises(LevelError, match="mirrored"):
        calibrate_level(readings, MountConfig())


def test_a_moving_robot_and_a_missing_tilt_are_refused():
    """Readings that wander, or a 'nose-up' that did not tilt, give an error saying what to redo."""
    rng = np.random.default_rng(4)
    wander = [DeviceAttitude(D(x), 0.0, 0.0) for x in rng.uniform(-1, 1, 50)]
    with pytest.raises(LevelError, match="moved while reading"):
        reduce_pose("level", wander)
    poses = calibration_poses()
    poses["nose-up"] = poses["level"]
    with pytest.raises(LevelError, match="tilted only"):
        calibrate_level(readings_for(MountConfig(), poses), MountConfig())


BASE = """# robot
[inclinometer]
protocol = "gx1"          # the 3DM-GX1
stale_timeout_s = 0.3

[inclinometer.mount]      # the device's axes
roll_deg = 0.0
pitch_deg = 0.0
yaw_deg = 180.0           # 180 = mounted facing backwards
roll_offset_deg = 0.0
pitch_offset_deg = 0.0
"""


@pytest.fixture
def emulators():
    th = EmulatorThread()
    started: list[InclinometerEmulator] = []

    def start(r_wb, mount=TRUE_MOUNT):
        att = euler(r_wb)
        emu = InclinometerEmulator(lambda: att, mount=Mount(mount), rate_hz=100, noise_std_deg=0.02)
        th.call(emu.start())
        started.append(emu)
        return emu.path

    yield start
    for emu in started:
        th.call(emu.stop())
    th.close()


def test_cli_against_emulators_on_ptys_writes_the_mount(tmp_path, emulators, capsys):
    """Four pty sessions through the real driver: the mount lands in the config, comments kept."""
    cfg = tmp_path / "mas.toml"
    cfg.write_text(BASE)
    poses = calibration_poses()
    order = ["level", "nose-up", "left-up", "turned"]
    ports = [emulators(poses[p]) for p in order]
    args = ["calibrate", "level", "--config", str(cfg), "--non-interactive", "--seconds", "0.4"]
    for p in ports:
        args += ["--port", p]
    args += ["--save-dir", str(tmp_path / "saved")]
    assert main(args) == 0, capsys.readouterr().err
    out = capsys.readouterr().out
    assert "inclinometer.mount.roll_deg" in out and "handedness checked" in out
    mount = load_mas_config(cfg).inclinometer.mount
    for r_wb in TEST_ATTITUDES:
        assert body_error_deg(mount, TRUE_MOUNT, r_wb) < 0.1
    text = cfg.read_text()
    assert (
        "# 180 = mounted facing backwards" in text
        and 'protocol = "gx1"          # the 3DM-GX1' in text
    )
    assert Path(str(cfg) + ".bak").read_text() == BASE
    # the saved readings reproduce the same result without the device
    cfg2 = tmp_path / "again.toml"
    cfg2.write_text(BASE)
    files = [str(tmp_path / "saved" / f"{p}.jsonl") for p in order]
    assert main(["calibrate", "level", "--config", str(cfg2), "--files", *files]) == 0
    assert load_mas_config(cfg2).inclinometer.mount == mount


def test_cli_with_a_missing_port_says_how_to_fix(tmp_path, capsys):
    """No device on the port: one line naming the port and the fix, exit 2, file untouched."""
    cfg = tmp_path / "mas.toml"
    cfg.write_text(BASE)
    args = ["calibrate", "level", "--config", str(cfg), "--non-interactive", "--quick"]
    assert main([*args, "--port", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err
    assert "does not exist" in err and "udev rule" in err and err.count("\n") == 1
    assert cfg.read_text() == BASE


def test_interactive_prompts_between_poses(tmp_path, monkeypatch, capsys):
    """Interactive: each pose is announced and waits for Enter; one port serves all poses."""
    th = EmulatorThread()
    poses = calibration_poses()
    order = ["level", "nose-up", "left-up", "turned"]
    current = {"att": euler(poses["level"])}
    emu = InclinometerEmulator(lambda: current["att"], mount=Mount(TRUE_MOUNT), rate_hz=100)
    th.call(emu.start())
    prompts: list[str] = []

    def enter(prompt: str = "") -> str:
        current["att"] = euler(poses[order[len(prompts)]])  # the user moves the robot
        prompts.append(prompt)
        return ""

    monkeypatch.setattr("builtins.input", enter)
    cfg = tmp_path / "mas.toml"
    cfg.write_text(BASE)
    try:
        args = ["calibrate", "level", "--config", str(cfg), "--port", emu.path, "--seconds", "0.3"]
        assert main(args) == 0, capsys.readouterr().err
    finally:
        th.call(emu.stop())
        th.close()
    out = capsys.readouterr().out
    assert len(prompts) == 4 and "[2/4] nose-up: Raise the FRONT" in out and "[4/4] turned" in out
    mount = load_mas_config(cfg).inclinometer.mount
    assert body_error_deg(mount, TRUE_MOUNT, TEST_ATTITUDES[1]) < 0.1
