"""Scenario files: the DESIGN.md §6 format, features, and one clear error per mistake."""

import subprocess
import sys

import numpy as np
import pytest

from common.config import ConfigError
from sim.scenario import load_scenario

GOOD = """
name = "side-slope-turn"
duration_s = 12.0
seed = 1

[vehicle]
cg_height_m = 0.70
track_width_m = 0.48
track_length_m = 0.70

[start]
x_m = 0.0
y_m = 0.0
yaw_deg = 10.0

[terrain]
heightmap = "map.npy"
resolution_m = 0.02
origin_m = [-2.0, -5.0]

[render]
ambient = 0.3
noise_std = 4.0
laser_peak = 200.0

[[operator]]
t_s = 0.0
v_mps = 0.86
omega_dps = 0.0

[[operator]]
t_s = 3.0
v_mps = 0.5
omega_dps = 30.0
deadman = false

[[fault]]
t_s = 4.0
kind = "camera_stall"
duration_s = 1.0
"""


def _map(ny: int = 500, nx: int = 500, value: float = 0.1) -> np.ndarray:
    return np.full((ny, nx), value, dtype=np.float32)


def test_contract_example_loads(write_scenario):
    """The DESIGN.md §6 example loads with every key in place and the map where it says."""
    s = load_scenario(write_scenario(GOOD, {"map.npy": _map()}))
    assert s.name == "side-slope-turn" and s.duration_s == 12.0 and s.seed == 1
    assert s.vehicle.cg_height_m == 0.70
    assert s.terrain.extent_m[:3] == (-2.0, -2.0 + 499 * 0.02, -5.0)
    assert float(s.terrain.sample(0.0, 0.0)) == pytest.approx(0.1)
    assert s.start.yaw_deg == 10.0
    assert s.render.laser_peak == 200.0
    first, second = s.operator_at(1.0), s.operator_at(3.5)
    assert first is not None and first.v_mps == 0.86
    assert second is not None and second.deadman is False and second.omega_dps == 30.0
    assert s.operator_at(-1.0) is None
    assert s.faults_at(4.5) == frozenset({"camera_stall"}) and s.faults_at(5.0) == frozenset()


def test_features_alone_and_on_a_heightmap(write_scenario):
    """Features build a map on their own (size_m) or add to a heightmap file."""
    alone = write_scenario(
        """
duration_s = 1.0
[terrain]
size_m = [6.0, 4.0]
resolution_m = 0.05
origin_m = [-1.0, -2.0]
[[terrain.feature]]
kind = "step"
start_m = [2.0, 0.0]
height_m = 0.2
""",
        name="a.toml",
    )
    s = load_scenario(alone)
    assert s.name == "a"
    assert float(s.terrain.sample(3.0, 0.0)) == pytest.approx(0.2)
    on_map = GOOD.replace(
        "[render]",
        '[[terrain.feature]]\nkind = "bump"\ncenter_m = [1.0, 0.0]\nradius_m = 0.5\nheight_m = 0.3\n\n[render]',
    )
    s2 = load_scenario(write_scenario(on_map, {"map.npy": _map()}, name="b.toml"))
    assert float(s2.terrain.sample(1.0, 0.0)) == pytest.approx(0.4)


@pytest.mark.parametrize(
    ("edit", "key", "words"),
    [
        (
            ("resolution_m = 0.02", "resolution_m = -1"),
            "terrain.resolution_m",
            "expected a value > 0",
        ),
        (
            ("resolution_m = 0.02", 'resolution_m = "fine"'),
            "terrain.resolution_m",
            "expected a number",
        ),
        (("duration_s = 12.0", ""), "duration_s", "missing"),
        (("seed = 1", "sede = 1"), "sede", "did you mean 'seed'"),
        (('kind = "camera_stall"', 'kind = "gps_loss"'), "fault[0].kind", "camera_stall"),
        (("t_s = 3.0", "t_s = 0.0"), "operator[1].t_s", "increasing"),
        (("v_mps = 0.5", ""), "operator[1].v_mps", "missing"),
        (("cg_height_m = 0.70", "cg_height_m = 0"), "vehicle.cg_height_m", "> 0"),
        (('heightmap = "map.npy"', 'heightmap = "nope.npy"'), "terrain.heightmap", "not found"),
        (("origin_m = [-2.0, -5.0]", "origin_m = [-2.0]"), "terrain.origin_m", "2 values"),
        (("x_m = 0.0", "x_m = 50.0"), "start", "not fully on the map"),
        (("ambient = 0.3", "ambient = 3"), "render.ambient", "<= 1"),
    ],
)
def test_errors_name_file_and_key(write_scenario, edit, key, words):
    """Each mistake gives one ConfigError naming the file and the key, with the fix."""
    path = write_scenario(GOOD.replace(*edit), {"map.npy": _map()})
    with pytest.raises(ConfigError) as e:
        load_scenario(path)
    msg = str(e.value)
    assert msg.startswith(f"{path}: key '{key}'"), msg
    assert words in msg and "Fix:" in msg


def test_bad_heightmap_arrays(write_scenario):
    """A 1-D array, NaN holes or a non-numeric array in the .npy are named errors."""
    for arr, words in (
        (np.zeros(10), "2-D"),
        (np.where(np.eye(5, dtype=bool), np.nan, 0.0), "NaN"),
        (np.array([["a", "b"], ["c", "d"]]), "real numbers"),
    ):
        with pytest.raises(ConfigError, match=words):
            load_scenario(write_scenario(GOOD, {"map.npy": arr}))


def test_not_toml(write_scenario):
    """A file that is not TOML is reported with the file name."""
    p = write_scenario("duration_s = = 3")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_scenario(p)


def test_cli_error_is_one_line_exit_2(write_scenario):
    """python -m sim check on a bad file prints one line naming the key, exits 2, no traceback."""
    p = write_scenario(GOOD.replace("resolution_m = 0.02", "resolution_m = 0"), {"map.npy": _map()})
    r = subprocess.run(
        [sys.executable, "-m", "sim", "check", str(p)], check=False, capture_output=True, text=True
    )
    assert r.returncode == 2
    assert "Traceback" not in r.stderr
    assert r.stderr.strip().count("\n") == 0 and "terrain.resolution_m" in r.stderr
