"""Terrain-prediction error against ground truth, ``paper`` versus ``full`` (not timed).

Runs the ray-cast harness of tests/terrain (a kinematic vehicle on straight and turning paths
over ramps, side slopes, a step, a rock under one track and bumps), and prints, per run and
mode, the roll and pitch errors in degrees (median, p95, max) at D_tr, and for ``full`` over
its whole corridor. Poses resting on assumed (FILLED) cells are excluded. Takes ~30 s.

``python -m bench.terrain_accuracy`` prints JSON.
"""

from __future__ import annotations

import json
import math
from typing import Any


def run() -> dict[str, Any]:
    from tests.terrain.accuracy import figures  # the harness lives with the tests

    def clean(x: Any) -> Any:
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, float):
            return None if math.isnan(x) else round(x, 3)
        return x

    result: dict[str, Any] = clean(figures())
    return result


if __name__ == "__main__":
    print(json.dumps(run(), indent=1))
