"""Laser-line extraction speed against numpy's ``max(axis=0)`` floor, and accuracy by condition.

``run()`` returns, per frame size, ``extract_us`` and ``floor_us`` (medians of interleaved
samples in the same run, on a frame rendered through the default sensor head) and their
``ratio`` (``ratio_best`` compares the fastest samples, i.e. an unloaded machine); the
brief's budget is 6x at 320x240 and 8x at 640x480. It also reports the error
(median, p99 in px), detection rate and false-detection rate for each rendered condition, and
the calibration errors recovered from rendered checkerboards and laser lines.
Run ``python -m bench.vision_bench`` to print the JSON.
"""

from __future__ import annotations

import json
import os
import timeit
from collections.abc import Callable
from typing import Any

import numpy as np

from mas.perception.calibration import (
    laser_plane_from_board,
    laser_plane_from_floor,
    normal_angle_deg,
    offset_change_mm,
)
from mas.perception.geometry import CameraIntrinsics, SensorHead, default_sensor_head
from mas.perception.laser_line import LaserLineConfig, LaserLineExtractor
from mas.perception.synthetic import (
    Checkerboard,
    CheckerboardRenderer,
    LineStyle,
    board_line_rows,
    board_poses,
    condition_frames,
    floor_line_rows,
    render_line,
)

SIZES = ((320, 240), (640, 480))


def rendered_frame(width: int, height: int, seed: int = 0) -> np.ndarray:
    """The laser on flat ground seen through the default head, textured ground, sensor noise."""
    rows = floor_line_rows(default_sensor_head(width, height))
    style = LineStyle(texture_std=6.0, noise_std=3.0)
    return render_line(rows, height, style, np.random.default_rng(seed))


def _interleaved_us(
    a: Callable[[], object], b: Callable[[], object], samples: int, number: int = 20
) -> tuple[dict[str, float], dict[str, float]]:
    """Per-call times (us) of a and b: median and best of alternating samples of ``number``
    calls each, so that machine load hits both alike."""
    ta, tb = [], []
    for _ in range(samples):
        ta.append(timeit.timeit(a, number=number) / number * 1e6)
        tb.append(timeit.timeit(b, number=number) / number * 1e6)
    return (
        {"median": float(np.median(ta)), "best": float(np.min(ta))},
        {"median": float(np.median(tb)), "best": float(np.min(tb))},
    )


def timing(width: int, height: int, samples: int = 300) -> dict[str, float]:
    img = rendered_frame(width, height)
    extract = LaserLineExtractor()
    paper = LaserLineExtractor(LaserLineConfig(method="paper"))
    extract(img)

    def floor() -> object:
        return img.max(axis=0)

    f, e = _interleaved_us(floor, lambda: extract(img), samples)
    _, p = _interleaved_us(floor, lambda: paper(img), max(1, samples // 10))
    return {
        "extract_us": round(e["median"], 2),
        "floor_us": round(f["median"], 2),
        "ratio": round(e["median"] / f["median"], 3),
        "ratio_best": round(e["best"] / f["best"], 3),
        "paper_us": round(p["median"], 2),
    }


def accuracy(width: int, height: int, seeds: tuple[int, ...] = (0, 1, 2)) -> dict[str, Any]:
    """Per condition over several seeds: median/p99 error, detection and false-detection rates."""
    extract = LaserLineExtractor()
    errors: dict[str, list[np.ndarray]] = {}
    hits: dict[str, list[np.ndarray]] = {}
    false: dict[str, list[np.ndarray]] = {}
    for seed in seeds:
        for name, f in condition_frames(width, height, seed=seed).items():
            line = extract(f.image)
            ok = line.valid & f.expect_line
            errors.setdefault(name, []).append(np.abs(line.rows[ok] - f.truth[ok]))
            hits.setdefault(name, []).append(line.valid[f.expect_line])
            false.setdefault(name, []).append(line.valid[~f.expect_line])
    out: dict[str, Any] = {}
    for name, errs in errors.items():
        err = np.concatenate(errs)
        det = np.concatenate(hits[name])
        fa = np.concatenate(false[name])
        out[name] = {
            "median_px": round(float(np.median(err)), 4) if err.size else None,
            "p99_px": round(float(np.percentile(err, 99)), 4) if err.size else None,
            "detection_rate": round(float(det.mean()), 4) if det.size else None,
            "false_rate": round(float(fa.mean()), 4) if fa.size else None,
            "false_columns": int(fa.size),
        }
    return out


def run() -> dict[str, Any]:
    result: dict[str, Any] = {}
    for w, h in SIZES:
        result[f"{w}x{h}"] = timing(w, h)
    result["conditions"] = {f"{w}x{h}": accuracy(w, h) for w, h in SIZES}
    result["calibration"] = calibration()
    result["budget_ratio"] = {"320x240": 6.0, "640x480": 8.0}
    result["load_average_1min"] = round(os.getloadavg()[0], 2)
    return result


# --- calibration on rendered data with known truth ---

TRUE_LENS = CameraIntrinsics(
    width_px=320,
    height_px=240,
    fx_px=305.0,
    fy_px=303.0,
    cx_px=162.0,
    cy_px=117.0,
    distortion=(-0.12, 0.02, 0.001, -0.0005, 0.0),
)


def calibration(views: int = 16, seed: int = 11) -> dict[str, Any]:
    """Intrinsics from rendered checkerboards, then the laser plane from rendered lines
    using the ESTIMATED intrinsics (the chain a user runs), against the truth."""
    from mas.calibrate.intrinsics import calibrate

    rng = np.random.default_rng(seed)
    board = Checkerboard()
    renderer = CheckerboardRenderer(TRUE_LENS)
    images = [
        (f"board_{i}", renderer.render(board, r, t, rng))
        for i, (r, t) in enumerate(board_poses(views, rng, board))
    ]
    res = calibrate(images, board.inner_corners, board.square_m)
    k, t = res.intrinsics, TRUE_LENS
    base = default_sensor_head()
    truth = SensorHead(TRUE_LENS, base.extrinsics, base.laser)
    estimated = SensorHead(k, base.extrinsics, base.laser)
    extract = LaserLineExtractor()
    style = LineStyle(texture_std=4.0)
    heights = [0.0, 0.05, 0.10]
    floor = [
        (f"floor_{z}", extract(render_line(floor_line_rows(truth, z), 240, style, rng)), z)
        for z in heights
    ]
    distances = [0.8, 1.0, 1.3]
    boards = [
        (f"board_{d}", extract(render_line(board_line_rows(truth, d), 240, style, rng)), d)
        for d in distances
    ]
    floor_fit = laser_plane_from_floor(estimated, floor).plane
    board_fit = laser_plane_from_board(k, boards).plane
    return {
        "intrinsics": {
            "views_used": res.used,
            "views": views,
            "rms_px": round(res.rms_px, 4),
            "fx_err_px": round(k.fx_px - t.fx_px, 3),
            "fy_err_px": round(k.fy_px - t.fy_px, 3),
            "cx_err_px": round(k.cx_px - t.cx_px, 3),
            "cy_err_px": round(k.cy_px - t.cy_px, 3),
            "distortion_err": [
                round(a - b, 5) for a, b in zip(k.distortion, t.distortion, strict=True)
            ],
        },
        "laser_plane_floor": {
            "heights_m": heights,
            "normal_err_deg": round(normal_angle_deg(floor_fit, truth.laser), 4),
            "offset_err_mm": round(offset_change_mm(floor_fit, truth.laser), 3),
        },
        "laser_plane_board": {
            "distances_m": distances,
            "normal_err_deg": round(normal_angle_deg(board_fit, truth.laser), 4),
            "offset_err_mm": round(offset_change_mm(board_fit, truth.laser), 3),
        },
    }


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
