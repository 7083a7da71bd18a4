"""`mas laser-line`: the JSON contract, the overlay, the summary and clear errors."""

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest

from mas.cli import main
from mas.perception.synthetic import LineStyle, render_line


@pytest.fixture
def line_png(tmp_path: Path) -> tuple[Path, np.ndarray]:
    truth = 120 + 15 * np.sin(np.arange(320) / 30.0)
    img = render_line(truth, 240, LineStyle(), np.random.default_rng(0))
    path = tmp_path / "frame.png"
    cv2.imwrite(str(path), img)
    return path, truth


def test_json_contract(line_png, capsys):
    """--json prints exactly width, height and one row (or null) per column."""
    path, truth = line_png
    assert main(["laser-line", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert list(out) == ["width", "height", "rows"]
    assert out["width"] == 320 and out["height"] == 240 and len(out["rows"]) == 320
    rows = np.array([np.nan if r is None else r for r in out["rows"]])
    assert np.nanmedian(np.abs(rows - truth)) < 0.2


def test_columns_without_line_are_null(tmp_path, capsys):
    """Columns with no line print null."""
    truth = np.full(64, 40.0)
    truth[10:20] = np.nan
    path = tmp_path / "gap.png"
    cv2.imwrite(str(path), render_line(truth, 80, LineStyle(), np.random.default_rng(1)))
    assert main(["laser-line", str(path), "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert all(r is None for r in rows[10:20]) and all(r is not None for r in rows[20:])


def test_colour_image_uses_the_configured_channel(tmp_path, capsys):
    """A BGR image is read through [camera] channel: a red line on green grass is found."""
    truth = np.full(100, 50.5)
    red = render_line(truth, 100, LineStyle(ambient=20.0), np.random.default_rng(2))
    bgr = np.stack([np.full_like(red, 30), np.full_like(red, 120), red], axis=2)
    path = tmp_path / "colour.png"
    cv2.imwrite(str(path), bgr)
    assert main(["laser-line", str(path), "--json"]) == 0
    rows = np.array(json.loads(capsys.readouterr().out)["rows"], float)
    np.testing.assert_allclose(rows, 50.5, atol=0.2)


def test_summary_and_overlay(line_png, tmp_path, capsys):
    """Without --json a short summary is printed; --overlay writes the detection in green."""
    path, truth = line_png
    out_png = tmp_path / "sub" / "overlay.png"
    assert main(["laser-line", str(path), "--overlay", str(out_png)]) == 0
    text = capsys.readouterr().out
    assert "320x240" in text and "320/320 columns" in text and "overlay written" in text
    over = cv2.imread(str(out_png))
    assert over is not None
    assert over.shape == (240, 320, 3)
    col = 100
    assert tuple(over[round(truth[col]), col]) == (0, 255, 0)


def test_paper_method_from_the_command_line(line_png, capsys):
    """--method paper runs eq 3-5; every column gets a row."""
    path, _ = line_png
    assert main(["laser-line", str(path), "--method", "paper", "--json"]) == 0
    rows = json.loads(capsys.readouterr().out)["rows"]
    assert None not in rows


def test_config_file_is_used(line_png, tmp_path, capsys):
    """[laser_line] from --config applies (a huge min_contrast rejects every column)."""
    path, _ = line_png
    cfg = tmp_path / "mas.toml"
    cfg.write_text("[laser_line]\nmin_contrast = 250\n")
    assert main(["laser-line", str(path), "--config", str(cfg), "--json"]) == 0
    assert set(json.loads(capsys.readouterr().out)["rows"]) == {None}


def _bad_path(kind: str, d: Path) -> Path:
    if kind == "missing":
        return d / "missing.png"
    if kind == "directory":
        return d
    text = d / "notes.png"
    text.write_text("hello")
    return text


@pytest.mark.parametrize(
    ("kind", "words"),
    [("missing", "no such file"), ("directory", "is a directory"), ("text", "not a readable")],
)
def test_bad_image_paths(tmp_path, capsys, kind, words):
    """Missing, directory and non-image paths exit 2 with one line naming the file."""
    target = _bad_path(kind, tmp_path)
    assert main(["laser-line", str(target), "--json"]) == 2
    err = capsys.readouterr().err
    assert words in err and err.count("\n") == 1 and str(target) in err


def test_bad_overlay_name(line_png, tmp_path, capsys):
    """An overlay name OpenCV cannot encode is a usage error, not a traceback."""
    path, _ = line_png
    assert main(["laser-line", str(path), "--overlay", str(tmp_path / "o.nope")]) == 2
    assert "use a .png name" in capsys.readouterr().err


def test_bad_config_exits_2(line_png, tmp_path, capsys):
    """A config error names the key and exits 2."""
    path, _ = line_png
    cfg = tmp_path / "mas.toml"
    cfg.write_text('[laser_line]\nmethod = "magic"\n')
    assert main(["laser-line", str(path), "--config", str(cfg)]) == 2
    assert "laser_line.method" in capsys.readouterr().err


def test_installed_command_has_no_traceback(tmp_path):
    """The installed `mas` executable reports a missing image in one line, exit status 2."""
    exe = Path(sys.executable).parent / "mas"
    p = subprocess.run(
        [str(exe), "laser-line", str(tmp_path / "x.png"), "--json"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert p.returncode == 2 and "Traceback" not in p.stderr and p.stdout == ""
