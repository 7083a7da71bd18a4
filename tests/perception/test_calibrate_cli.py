"""`mas calibrate intrinsics` and `mas calibrate laser-plane` end to end on rendered images."""

import shutil
from pathlib import Path

import numpy as np
import pytest

from mas.cli import main
from mas.config import load_mas_config
from mas.perception.calibration import normal_angle_deg, offset_change_mm
from tests.perception.conftest import TRUE_LENS, BoardSet, true_head

BASE_CONFIG = """# test robot
[vehicle]
cg_height_m = 0.65

[laser_line]
min_contrast = 25
"""


@pytest.fixture
def config(tmp_path: Path) -> Path:
    p = tmp_path / "mas.toml"
    p.write_text(BASE_CONFIG)
    return p


def _intrinsics_args(boards: BoardSet, config: Path) -> list[str]:
    return [
        "calibrate",
        "intrinsics",
        "--images",
        str(boards.directory / "*.png"),
        "--board",
        "9x6",
        "--square-m",
        "0.025",
        "--config",
        str(config),
    ]


def test_intrinsics_written_into_the_config(board_images, config, capsys):
    """The result lands in [sensor_head.intrinsics]; the rest of the file and a backup stay."""
    assert main(_intrinsics_args(board_images, config)) == 0
    out = capsys.readouterr().out
    assert "RMS reprojection error" in out and "sensor_head.intrinsics.fx_px" in out
    assert "board_00.png" in out and f"wrote [sensor_head] to {config}" in out
    cfg = load_mas_config(config)
    assert abs(cfg.sensor_head.intrinsics.fx_px - TRUE_LENS.fx_px) < 1.0
    assert cfg.vehicle.cg_height_m == 0.65 and cfg.laser_line.min_contrast == 25
    assert config.read_text().startswith("# test robot\n[vehicle]\ncg_height_m = 0.65\n")
    assert Path(str(config) + ".bak").read_text() == BASE_CONFIG


def test_dry_run_writes_nothing(board_images, config, capsys):
    """--dry-run prints the result and changes but leaves the file alone."""
    assert main([*_intrinsics_args(board_images, config), "--dry-run"]) == 0
    assert "dry run" in capsys.readouterr().out
    assert config.read_text() == BASE_CONFIG and not Path(str(config) + ".bak").exists()


def test_too_few_images_exit_2(board_images, config, tmp_path, capsys):
    """Three board images: a one-line error saying how many are needed, file untouched."""
    few = tmp_path / "few"
    few.mkdir()
    for p in sorted(board_images.directory.glob("*.png"))[:3]:
        shutil.copy(p, few / p.name)
    args = _intrinsics_args(board_images, config)
    args[3] = str(few / "*.png")
    assert main(args) == 2
    err = capsys.readouterr().err
    assert "at least 8 are needed" in err and err.count("\n") == 1
    assert config.read_text() == BASE_CONFIG


@pytest.mark.parametrize(
    ("change", "words"),
    [
        (("--board", "9by6"), "COLSxROWS"),
        (("--square-m", "-1"), "positive length"),
        (("--images", "/nonexistent/*.png"), "matched no files"),
    ],
)
def test_bad_arguments_exit_2(board_images, config, capsys, change, words):
    """Malformed --board, --square-m and empty globs are usage errors."""
    args = _intrinsics_args(board_images, config)
    i = args.index(change[0])
    args[i + 1] = change[1]
    assert main(args) == 2
    assert words in capsys.readouterr().err


def test_laser_plane_floor_method(floor_images, config, capsys):
    """--floor with three heights recovers the plane and writes [sensor_head.laser]."""
    directory, heights = floor_images
    config.write_text(BASE_CONFIG + "\n" + _head_toml())
    args = [
        "calibrate",
        "laser-plane",
        "--images",
        str(directory / "line_*.png"),
        "--floor",
        "--floor-heights-m",
        ",".join(str(h) for h in heights),
        "--config",
        str(config),
    ]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "residuals" in out and "theta_lp" in out and "meets flat ground" in out
    got = load_mas_config(config).sensor_head.laser
    truth = true_head().laser
    assert normal_angle_deg(got, truth) < 0.1 and offset_change_mm(got, truth) < 1.0


def test_laser_plane_board_method(board_line_images, config, capsys):
    """--board-distances recovers the plane from a board facing the camera."""
    directory, distances = board_line_images
    config.write_text(BASE_CONFIG + "\n" + _head_toml())
    args = [
        "calibrate",
        "laser-plane",
        "--images",
        str(directory / "line_*.png"),
        "--board-distances",
        ",".join(str(d) for d in distances),
        "--config",
        str(config),
    ]
    assert main(args) == 0
    got = load_mas_config(config).sensor_head.laser
    assert normal_angle_deg(got, true_head().laser) < 0.1


def test_laser_plane_argument_errors(board_line_images, config, capsys):
    """A distance count that does not match the images, or one floor height, exit 2."""
    directory, _ = board_line_images
    base = [
        "calibrate",
        "laser-plane",
        "--images",
        str(directory / "line_*.png"),
        "--config",
        str(config),
    ]
    assert main([*base, "--board-distances", "1.0,1.2"]) == 2
    assert "expected 3 numbers" in capsys.readouterr().err
    assert main([*base, "--floor"]) == 2
    assert "--laser-origin-m" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main([*base, "--floor", "--board-distances", "1,2,3"])


def test_calibrate_needs_a_subcommand(capsys):
    """`mas calibrate` alone is an argparse usage error listing the subcommands."""
    with pytest.raises(SystemExit) as e:
        main(["calibrate"])
    assert e.value.code == 2
    assert "intrinsics" in capsys.readouterr().err


def _head_toml() -> str:
    """The true head as a [sensor_head] section (the camera pose must be known for --floor)."""
    from common.config import to_mapping
    from mas.calibrate.toml_writer import dumps_table
    from mas.perception.sensor_head import SensorHeadConfig

    h = true_head()
    cfg = SensorHeadConfig(h.intrinsics, h.extrinsics, h.laser)
    text = dumps_table("sensor_head", to_mapping(cfg))
    # start from a wrong laser plane so the calibration has something to change
    return text.replace(
        f"offset_m = {h.laser.offset_m!r}", f"offset_m = {h.laser.offset_m + 0.05!r}"
    )


def test_head_toml_helper_really_perturbs_the_plane():
    """The starting config for the laser-plane tests differs from the truth."""
    import tomllib

    assert tomllib.loads(_head_toml())["sensor_head"]["laser"]["offset_m"] != pytest.approx(
        true_head().laser.offset_m
    )
    assert np.isfinite(true_head().laser.offset_m)
