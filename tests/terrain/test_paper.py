"""``paper`` mode: eq 9-16 on hand-made lines, including its documented flaws."""

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

from mas.terrain import PaperTerrainModel, SensorHealth
from vehicle.params import VehicleParams
from vehicle.prediction import TerrainPrediction, TerrainStatus

FloatArray = npt.NDArray[np.float64]

P = VehicleParams()
Y = np.linspace(-0.6, 0.6, 121)


def line(x_b: float, z_of_y: Callable[[FloatArray], FloatArray]) -> FloatArray:
    """A laser line at body x = x_b with heights z(y) (the vehicle level)."""
    return np.stack([np.full(Y.size, x_b), Y, z_of_y(Y)], axis=1)


def level_line(z: float) -> FloatArray:
    """A line at 1.05 m whose points all sit at height z."""
    return line(1.05, lambda y: np.full_like(y, z))


def drive(
    model: PaperTerrainModel, lines: list[FloatArray], v: float = 0.3, dt: float = 0.1, **kw: Any
) -> list[TerrainPrediction]:
    out = []
    for k, pts in enumerate(lines):
        out.append(model.update(k * dt, pts, v, 0.0, 0.0, 0.0, **kw))
    return out


def test_unknown_until_enough_history_then_flat():
    """No prediction until the stored line has been carried back to D_tr (dk = 13 cycles) and
    then L_fr further for eq 13 (24 more): cycle 37 is the first; flat ground is level."""
    preds = drive(PaperTerrainModel(P), [line(1.05, np.zeros_like)] * 45)
    assert all(p.status == TerrainStatus.UNKNOWN for p in preds[:37])
    assert preds[37].status == TerrainStatus.OK
    last = preds[-1]
    assert last.status == TerrainStatus.OK and len(last.samples) == 1
    s = last.samples[0]
    assert s.distance_m == P.d_tr_m and s.roll_rad == 0.0 and s.pitch_rad == 0.0


def test_eq10_search_and_step3_interpolation():
    """v = 0.3 m/s, T = 0.1 s, line at 1.05 m: dk = 13 (0.66 < 0.68 <= 0.69) and P' is 1/3 of
    the way from P(k-12) to P(k-13)."""
    m = PaperTerrainModel(P)
    lines = [level_line(0.01 * k) for k in range(20)]
    drive(m, lines)
    assert m.last_contact is not None
    right, left = m.last_contact
    k = 19
    expected = 0.01 * (k - 12) + (1 / 3) * (0.01 * (k - 13) - 0.01 * (k - 12))
    assert right[2] == pytest.approx(expected, abs=1e-12)
    assert left[2] == pytest.approx(expected, abs=1e-12)


def test_left_side_higher_is_positive_roll():
    """Eq 9 and 12 with the sign convention: left track higher gives roll > 0, equal to the
    slope across the tracks."""
    slope = math.tan(math.radians(8))
    preds = drive(PaperTerrainModel(P), [line(1.05, lambda y: slope * y)] * 45)
    assert math.degrees(preds[-1].samples[0].roll_rad) == pytest.approx(8.0, abs=1e-6)


def test_ramp_ahead_gives_nose_up_pitch():
    """Eq 13-16: terrain rising ahead (stored heights growing line after line) pitches nose up
    (negative) by atan(rise / run)."""
    rise = math.tan(math.radians(10)) * 0.03  # each line 0.03 m further along a 10 deg ramp
    lines = [level_line(rise * k) for k in range(60)]
    preds = drive(PaperTerrainModel(P), lines)
    assert math.degrees(preds[-1].samples[0].pitch_rad) == pytest.approx(-10.0, abs=1e-6)


def test_omega_is_ignored():
    """The paper's flaw: turning changes nothing in the prediction."""
    lines = [line(1.05, lambda y: 0.1 * y)] * 45
    a = drive(PaperTerrainModel(P), lines)[-1]
    m = PaperTerrainModel(P)
    b = [m.update(k * 0.1, pts, 0.3, 1.0, 0.0, 0.0) for k, pts in enumerate(lines)][-1]
    assert a == b


def test_missing_line_and_sensor_health_are_explicit():
    """NaN lines give UNKNOWN, a stale or faulty sensor STALE / FAULT: never a flat guess."""
    m = PaperTerrainModel(P)
    nan_line = np.full((50, 3), np.nan)
    assert drive(m, [nan_line] * 20)[-1].status == TerrainStatus.UNKNOWN
    assert m.update(3.0, np.empty((0, 3)), 0.3, 0.0, 0.0, 0.0).status == TerrainStatus.UNKNOWN
    ok = [line(1.05, np.zeros_like)] * 45
    m2 = PaperTerrainModel(P)
    drive(m2, ok)
    stale = m2.update(5.0, ok[0], 0.3, 0.0, 0.0, 0.0, camera=SensorHealth.STALE)
    assert stale.status == TerrainStatus.STALE and stale.samples == ()
    fault = m2.update(5.1, ok[0], 0.3, 0.0, 0.0, 0.0, inclinometer=SensorHealth.FAULT)
    assert fault.status == TerrainStatus.FAULT
    assert m2.update(5.2, ok[0], math.nan, 0.0, 0.0, 0.0).status == TerrainStatus.FAULT


def test_standing_still_keeps_history_bounded():
    """Standing for a long time does not grow the history (entries at one place merge)."""
    m = PaperTerrainModel(P)
    for k in range(500):
        m.update(k * 0.1, line(1.05, np.zeros_like), 0.0, 0.0, 0.0, 0.0)
    assert len(m._hist) == 1


def test_trimmed_history_predicts_like_the_recent_entries():
    """A history trimmed to max_history predicts exactly (bit for bit) what a model fed only
    those recent cycles predicts: the kept columns follow the entries through trims, stops and
    the eq 14 write-back."""
    rng = np.random.default_rng(3)
    lines = [
        np.stack([np.full(Y.size, 1.05), Y, 0.02 * np.sin(3 * Y + 0.2 * k)], axis=1)
        for k in range(160)
    ]
    speeds = [0.0 if 40 <= k < 46 else 0.3 + 0.1 * rng.random() for k in range(160)]
    pitches = rng.normal(0.0, 0.02, 160).tolist()
    keep = 60
    trimmed = PaperTerrainModel(P, max_history=keep)
    got = [
        trimmed.update(k * 0.1, pts, speeds[k], 0.0, 0.0, pitches[k]) for k, pts in enumerate(lines)
    ]
    assert len(trimmed._hist) == keep
    fresh = PaperTerrainModel(P)
    start = 160 - keep
    want = [
        fresh.update(k * 0.1, lines[k], speeds[k], 0.0, 0.0, pitches[k]) for k in range(start, 160)
    ]
    assert got[-1].status == TerrainStatus.OK
    assert got[-1] == want[-1]
    rows = trimmed._cols[:keep]
    assert rows[:, 0].tolist() == [e.t for e in trimmed._hist]
    assert rows[:, 9].tolist() == pytest.approx([e.z_front for e in trimmed._hist], nan_ok=True)
