"""Laser-line extraction speed against numpy's ``max(axis=0)`` floor, and accuracy by condition.

``run()`` returns, per frame size, ``extract_us`` and ``floor_us`` (medians of interleaved
samples in the same run, on a frame rendered through the default sensor head) and their
``ratio`` (``ratio_best`` compares the fastest samples, i.e. an unloaded machine); the
brief's budget is 6x at 320x240 and 8x at 640x480. It also reports the error
(median, p99 in px), detection rate and false-detection rate for each rendered condition.
Run ``python -m bench.vision_bench`` to print the JSON.
"""

from __future__ import annotations

import json
import os
import timeit
from collections.abc import Callable
from typing import Any

import numpy as np

from mas.perception.geometry import default_sensor_head
from mas.perception.laser_line import LaserLineConfig, LaserLineExtractor
from mas.perception.synthetic import LineStyle, condition_frames, floor_line_rows, render_line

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
    _, p = _interleaved_us(floor, lambda: paper(img), samples // 10)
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
    result["budget_ratio"] = {"320x240": 6.0, "640x480": 8.0}
    result["load_average_1min"] = round(os.getloadavg()[0], 2)
    return result


if __name__ == "__main__":
    print(json.dumps(run(), indent=2))
