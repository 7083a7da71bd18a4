"""``full`` mode behaviour on ray-cast runs: explicit unknowns, flags, memory, handedness."""

import math
from typing import Any

import numpy as np
import pytest

from mas.terrain import FullTerrainModel, SensorHealth, TerrainConfig
from mas.terrain.mapping import check_fits
from tests.terrain import harness as H
from vehicle.prediction import MAX_SAMPLES, SampleFlag, TerrainPrediction, TerrainStatus

P = H.PARAMS


def run(
    kind: str,
    v: float = 0.4,
    w: float = 0.0,
    seconds: float = 6.0,
    cfg: TerrainConfig | None = None,
    upto: int | None = None,
    **kw: Any,
) -> tuple[FullTerrainModel, tuple[H.Frame, ...], list[TerrainPrediction]]:
    frames = H.drive(kind, v, w, seconds)
    m = FullTerrainModel(P, cfg or TerrainConfig())
    preds = []
    for f in frames[:upto]:
        preds.append(
            m.update(f.t_s, f.points_b, f.v_mps, f.omega_rad_s, f.roll_rad, f.pitch_rad, **kw)
        )
    return m, frames, preds


def test_every_prediction_fits_the_packet():
    """At most 8 samples, CURRENT first, all finite, distances within the corridor."""
    _, _, preds = run("rock_left")
    for p in preds:
        assert 1 <= len(p.samples) <= MAX_SAMPLES
        assert p.samples[0].flags & SampleFlag.CURRENT and p.samples[0].distance_m == 0.0
        assert all(s.is_finite() for s in p.samples)
        assert all(-1.1 <= s.distance_m <= 1.5 for s in p.samples)


def test_startup_blind_zone_is_filled_and_flagged():
    """At start-up the ground up to the first line takes the current attitude (FILLED), so the
    robot may start; with the fill off the path ahead is unknown."""
    _, _, preds = run("flat", seconds=4.0, upto=1)
    p = preds[0]
    assert p.status == TerrainStatus.OK and p.unknown_distance_m > 0.5
    assert any(s.flags & SampleFlag.FILLED for s in p.samples[1:])
    cfg = TerrainConfig(blind_zone_fill="off")
    _, _, off = run("flat", seconds=4.0, upto=1, cfg=cfg)
    assert off[0].unknown_distance_m <= cfg.path_step_m  # only the footprint it stands on


def test_flat_run_is_level_known_ahead_and_behind():
    """Driving on flat ground: level everywhere, sensed to about the line, and the terrain
    driven over is known behind (for reversing) up to max_behind_m."""
    _, _, preds = run("flat", seconds=4.0)
    last = preds[-1]
    assert last.status == TerrainStatus.OK
    assert 0.55 < last.unknown_distance_m <= last.sensed_distance_m < 1.0
    assert last.known_behind_m == pytest.approx(TerrainConfig().max_behind_m, abs=0.05)
    assert all(abs(s.roll_rad) < 1e-6 and abs(s.pitch_rad) < 1e-6 for s in last.samples)


def test_behind_samples_when_reversing():
    """With reverse=True the samples include the known terrain behind, flagged BEHIND."""
    frames = H.drive("flat", 0.4, 0.0, 4.0)
    m = FullTerrainModel(P, TerrainConfig())
    for f in frames:
        last = m.update(f.t_s, f.points_b, f.v_mps, 0.0, f.roll_rad, f.pitch_rad, reverse=True)
    behind = [s for s in last.samples if s.flags & SampleFlag.BEHIND]
    assert behind and all(s.distance_m < 0 for s in behind)


@pytest.mark.parametrize(("kind", "sign"), [("rock_left", 1), ("rock_right", -1)])
def test_rock_under_one_track_handedness(kind, sign):
    """A rock under the LEFT track predicts positive roll, under the right negative."""
    _, _, preds = run(kind)
    rolls = [s.roll_rad for p in preds for s in p.samples[1:]]
    extreme = max(rolls, key=abs)
    assert math.copysign(1, extreme) == sign and abs(math.degrees(extreme)) > 5


def test_hazard_closer_than_d_tr_is_remembered():
    """Once the laser has passed a rock, the samples still carry it closer than D_tr
    (flagged REMEMBERED) until the vehicle reaches it."""
    _, frames, preds = run("rock_left")
    seen = False
    for f, p in zip(frames, preds, strict=True):
        ahead = 2.5 - (f.x_m + P.track_length_m / 2)  # rock's near edge beyond the tracks
        if 0.05 < ahead < 0.25:  # within D_tr of the centre, long out of the laser's view
            hits = [
                s
                for s in p.samples
                if s.flags & SampleFlag.REMEMBERED and s.roll_rad > math.radians(5)
            ]
            assert hits, f"rock {ahead:.2f} m ahead not in the samples"
            seen = True
    assert seen


def test_sensor_health_and_bad_input_are_explicit():
    """Faults and staleness set the status; a stale camera keeps the remembered terrain; bad
    odometry is a FAULT; nothing raises."""
    m, frames, _ = run("flat", seconds=4.0)
    f = frames[-1]
    stale = m.update(f.t_s + 0.1, f.points_b, 0.4, 0.0, 0.0, 0.0, camera=SensorHealth.STALE)
    assert stale.status == TerrainStatus.STALE and len(stale.samples) > 1
    fault = m.update(f.t_s + 0.2, f.points_b, 0.4, 0.0, 0.0, 0.0, camera=SensorHealth.FAULT)
    assert fault.status == TerrainStatus.FAULT
    imu = m.update(f.t_s + 0.3, f.points_b, 0.4, 0.0, 0.0, 0.0, inclinometer=SensorHealth.FAULT)
    assert imu.status == TerrainStatus.FAULT
    assert imu.samples[0].flags == SampleFlag.CURRENT | SampleFlag.REMEMBERED
    assert m.update(f.t_s + 0.4, f.points_b, math.nan, 0.0, 0.0, 0.0).status == TerrainStatus.FAULT
    assert m.update(f.t_s + 0.5, np.zeros((3, 2)), 0.4, 0.0, 0.0, 0.0).status != TerrainStatus.OK
    assert m.stats.bad_input >= 2


def test_missing_lines_become_unknown_after_the_dropout_time():
    """One missing line keeps OK (memory covers it); longer without lines is UNKNOWN, and the
    empty line never reads as flat ground."""
    m, frames, _ = run("flat", seconds=4.0)
    t = frames[-1].t_s
    nan_line = np.full((320, 3), np.nan)
    assert m.update(t + 0.1, nan_line, 0.4, 0.0, 0.0, 0.0).status == TerrainStatus.OK
    late = m.update(t + 0.5, np.empty((0, 3)), 0.4, 0.0, 0.0, 0.0)
    assert late.status == TerrainStatus.UNKNOWN


def test_corridor_window_must_fit():
    """A corridor longer than the grid window can hold is a configuration error."""
    with pytest.raises(ValueError, match="max_ahead_m"):
        check_fits(P, TerrainConfig(max_ahead_m=3.0))


def test_lone_noise_points_do_not_make_false_hazards():
    """Noise spikes (one column each, 10-15 cm above the ground nearer than the line, as the
    vignetted image corners give) are dropped: the flat run stays level and free."""
    frames = H.drive("flat", 0.4, 0.0, 4.0)
    m = FullTerrainModel(P, TerrainConfig())
    rng = np.random.default_rng(5)
    worst = 0.0
    for f in frames:
        pts = np.array(f.points_b, dtype=np.float64)
        for col in rng.choice(pts.shape[0], 3, replace=False):
            pts[col] = (rng.uniform(0.55, 0.9), rng.choice([-1, 1]) * 0.25, 0.13)
            if col + 1 < pts.shape[0]:
                pts[col + 1] = np.nan  # a lone spike: its neighbour has no line
        p = m.update(f.t_s, pts, f.v_mps, f.omega_rad_s, f.roll_rad, f.pitch_rad)
        worst = max(worst, *(max(abs(s.roll_rad), abs(s.pitch_rad)) for s in p.samples))
    assert math.degrees(worst) < 2.0


def test_connected_points_keeps_the_line_and_drops_lone_spikes():
    """A continuous line (and its ends) is kept; a point no near column continues is dropped."""
    from mas.terrain.mapping import connected_points

    y = np.linspace(0.4, -0.4, 41)
    pts = np.stack([np.full_like(y, 1.05), y, np.zeros_like(y)], axis=1)
    pts[20] = (0.6, 0.0, 0.14)  # a spike inside the line
    pts[30:38] = np.nan
    pts[35] = (1.05, y[35], 0.0)  # alone between gaps wider than two columns
    valid = np.isfinite(pts[:, 0])
    kept = connected_points(pts, valid)
    assert not kept[20] and not kept[35]
    assert kept[:20].all() and kept[21:30].all() and kept[38:].all()


def test_connected_points_drops_a_pair_of_spikes_and_keeps_sparse_line_pieces():
    """Two detections side by side (two columns apart, 2 cm from each other) where the line is
    absent are noise, not a line: dropped (hazardous-1-084: a camera's fixed-pattern pair
    triangulated 15-25 cm above the ground under a track and propped up the predicted roll
    over a no-go side slope). A dim line seen in every other column (pieces of three or more)
    is kept, ends included."""
    from mas.terrain.mapping import connected_points

    n = 60
    pts = np.full((n, 3), np.nan)
    pts[10] = (0.68, 0.21, 0.15)  # the pair: no third point continues it
    pts[12] = (0.66, 0.20, 0.15)
    y = np.linspace(0.0, -0.3, 20)
    for i in range(30, 50, 2):  # a dim line: every other column, 3 cm apart
        pts[i] = (1.05, y[i - 30], 0.0)
    pts[55] = (1.05, -0.35, 0.0)  # a lone point
    valid = np.isfinite(pts[:, 0])
    kept = connected_points(pts, valid)
    assert not kept[10] and not kept[12] and not kept[55]
    assert kept[30:50:2].all()
    assert int(kept.sum()) == 10
