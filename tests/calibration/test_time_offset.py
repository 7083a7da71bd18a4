"""`mas calibrate time-offset`: the camera-inclinometer delay from a synthetic recording of a
robot pitching on a flat floor, made with a known delay; low-confidence cases are refused."""

from pathlib import Path

import numpy as np
import pytest

from common.recorder import Recorder
from mas.calibrate.synthetic import write_pitching_drive
from mas.calibrate.time_offset import IMU_CHANNEL, LINE_CHANNEL, estimate_delay, line_pitch
from mas.cli import main
from mas.config import load_mas_config
from mas.perception.geometry import default_sensor_head
from tests.calibration.scenes import config_text

HEAD = default_sensor_head()


@pytest.fixture
def config(tmp_path: Path) -> Path:
    p = tmp_path / "mas.toml"
    p.write_text(config_text(HEAD))
    return p


@pytest.mark.parametrize("delay_s", [0.047, -0.02, 0.0])
def test_delay_recovered_from_a_recording(tmp_path, config, capsys, delay_s):
    """The known delay comes back within 1 ms and lands in [sensor_sync] imu_delay_s."""
    rec = tmp_path / "drive.mcap"
    write_pitching_drive(rec, HEAD, imu_delay_s=delay_s, seed=abs(int(delay_s * 1000)) + 5)
    assert main(["calibrate", "time-offset", "--recording", str(rec), "--config", str(config)]) == 0
    out = capsys.readouterr().out
    assert "confidence: high" in out and "sensor_sync.imu_delay_s" in out
    got = load_mas_config(config).sensor_sync.imu_delay_s
    assert got == pytest.approx(delay_s, abs=0.001)


def test_line_pitch_is_the_body_pitch_on_flat_floor():
    """A body pitched 1.5 deg nose down sees the floor rise ahead: the line implies +1.5 deg."""
    from mas.calibrate.synthetic import head_on_floor
    from mas.perception.synthetic import floor_line_rows

    rows = floor_line_rows(head_on_floor(HEAD, 0.0, np.radians(1.5)))
    pts = HEAD.triangulate(np.arange(rows.size, dtype=np.float64), rows)
    assert np.degrees(line_pitch(pts)) == pytest.approx(1.5, abs=0.01)


def test_a_still_robot_is_not_confident(tmp_path, config, capsys):
    """No pitch motion: the estimate is refused (one line saying what to record), nothing written."""
    before = config.read_text()
    rec = tmp_path / "still.mcap"
    from mas.perception.synthetic import floor_line_rows

    line = floor_line_rows(HEAD)
    rng = np.random.default_rng(0)
    with Recorder(rec) as r:
        for k in range(300):
            t = 10 + k * 0.1
            noisy = line + rng.normal(0, 0.1, line.shape)
            r.write(LINE_CHANNEL, int(t * 1e9), {"t_s": t, "rows": noisy.tolist()})
            for j in range(10):
                ti = t + j * 0.01
                r.write(
                    IMU_CHANNEL,
                    int(ti * 1e9),
                    {"t_s": ti, "roll_rad": 0.0, "pitch_rad": rng.normal(0, 3e-4)},
                )
    assert main(["calibrate", "time-offset", "--recording", str(rec), "--config", str(config)]) == 2
    err = capsys.readouterr().err
    assert "not confident" in err and "hardly pitched" in err and err.count("\n") == 1
    assert config.read_text() == before


def test_periodic_motion_is_ambiguous():
    """A pure sine aligns every period: the estimator says so instead of picking one."""
    tf = np.arange(0, 30, 0.1)
    ti = np.arange(0, 30, 0.01)

    def wave(t: np.ndarray) -> np.ndarray:
        out: np.ndarray = np.radians(0.5) * np.sin(2 * np.pi * 3.0 * t)
        return out

    est = estimate_delay(tf, wave(tf), ti, wave(ti - 0.03))
    assert not est.confident and any("another lag" in p for p in est.problems)


def test_set_by_hand_and_missing_channels(tmp_path, config, capsys):
    """--set-s writes the key; a recording without the channels is a one-line error."""
    assert main(["calibrate", "time-offset", "--set-s", "0.025", "--config", str(config)]) == 0
    assert load_mas_config(config).sensor_sync.imu_delay_s == 0.025
    assert "# test robot" in config.read_text()
    empty = tmp_path / "empty.mcap"
    with Recorder(empty) as r:
        r.write("other", 0, {"x": 1})
    capsys.readouterr()
    assert (
        main(["calibrate", "time-offset", "--recording", str(empty), "--config", str(config)]) == 2
    )
    assert "needs channels 'mas/line' and 'mas/imu'" in capsys.readouterr().err
