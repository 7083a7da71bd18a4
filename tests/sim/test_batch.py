"""``python -m sim batch``: scenario folders and families x modes, reports and the CSV summary."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from sim.batch import COLUMNS, Job, csv_text, plan, run_job, summary_row
from sim.cli import main
from sim.families import tables

FLAT = """
name = "flat"
duration_s = 2.0
seed = 3
[terrain]
size_m = [6.0, 4.0]
resolution_m = 0.02
[[operator]]
t_s = 0.0
v_mps = 0.4
omega_dps = 0.0
"""

DESCENT_BRAKE = """
name = "descent-brake"
duration_s = 6.0
[terrain]
size_m = [10.0, 4.0]
resolution_m = 0.02
origin_m = [-1.0, -2.0]
[[terrain.feature]]
kind = "ramp"
start_m = [2.0, 0.0]
length_m = 6.0
slope_deg = -22.0
[[operator]]
t_s = 0.0
v_mps = 0.6
omega_dps = 0.0
[[operator]]
t_s = 4.0
v_mps = 0.0
omega_dps = 0.0
"""


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    d = tmp_path / "scenarios"
    d.mkdir()
    (d / "a-flat.toml").write_text(FLAT)
    (d / "b-descent.toml").write_text(DESCENT_BRAKE)
    (d / "notes.txt").write_text("not a scenario")
    return d


def _csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("jobs", [1, 2])
def test_folder_batch_writes_reports_and_the_summary(folder, tmp_path, capsys, jobs):
    """Two scenarios x one mode: one report per run and a CSV row each, in folder order, with
    the run's outcome (the braking descent tips forward, the flat run does not)."""
    out = tmp_path / f"out{jobs}"
    argv = ["batch", str(folder), "--supervisor", "none", "--render", "off"]
    rc = main([*argv, "--out", str(out), "--jobs", str(jobs), "--log-level", "error"])
    assert rc == 0
    rows = _csv(out / "summary.csv")
    assert list(rows[0]) == list(COLUMNS)
    assert [(r["scenario"], r["mode"]) for r in rows] == [
        ("flat", "none"),
        ("descent-brake", "none"),
    ]
    flat, descent = rows
    assert flat["turnover"] == "false" and flat["kind"] == "" and flat["end_reason"] == "duration"
    assert descent["turnover"] == "true" and descent["kind"] == "pitch_forward"
    assert float(descent["min_margin"]) < 0 < float(flat["min_margin"])
    for r in rows:
        report = json.loads((out / r["report"]).read_text())
        assert report["supervisor"] == "none" and report["runner"] == "virtual-time"
        assert float(r["distance_m"]) == report["distance_m"]
        assert float(r["restricted_s"]) == report["restricted_s"] == 0.0
    printed = capsys.readouterr().out
    assert "descent-brake" in printed and "pitch_forward" in printed


def test_jobs_are_scenario_major_with_every_mode_and_family_labels():
    """A family batch runs each member under each mode; labels are the members' names."""
    jobs = plan(family=("benign", 1, 2), modes=("none", "full"))
    names = [t["name"] for t in tables("benign", 1, 2)]
    assert [(j.label, j.mode) for j in jobs] == [
        (names[0], "none"),
        (names[0], "full"),
        (names[1], "none"),
        (names[1], "full"),
    ]
    assert [j.index for j in jobs] == [0, 1, 2, 3]
    assert all(j.table is not None and j.path is None for j in jobs)


def test_a_failing_run_gives_an_error_row_not_a_lost_batch(tmp_path):
    """A run that raises is reported as end_reason 'error' with the message; the CSV keeps it."""
    job = Job(0, "gone", "none", False, False, path=str(tmp_path / "gone.toml"))
    index, report = run_job(job)
    assert index == 0 and report["end_reason"] == "error" and "gone.toml" in report["error"]
    text = csv_text([summary_row(job, report)])
    assert text.splitlines()[1].startswith("gone,none,,,,,,error,gone__none.json")


@pytest.mark.parametrize(
    ("argv", "needle"),
    [
        (["no/such/folder", "--supervisor", "none"], "not a folder"),
        (["{empty}", "--supervisor", "none"], "no .toml scenario files"),
        (["{folder}", "--supervisor", "none,bogus"], "unknown mode bogus"),
        (["{folder}", "--supervisor", ","], "unknown mode"),
        (["--family", "rocky", "--supervisor", "none"], "--family: expected one of"),
        (["benign", "--count", "0", "--supervisor", "none"], "--count within"),
        (["{folder}", "--family", "benign", "--supervisor", "none"], "not both"),
        (["{folder}", "--supervisor", "none", "--jobs", "0"], "--jobs must be"),
        (["--supervisor", "none"], "no scenarios"),
    ],
)
def test_bad_arguments_are_one_line_usage_errors(folder, tmp_path, capsys, argv, needle):
    """Bad folders, modes, families and counts exit 2 with one line naming the problem."""
    empty = tmp_path / "empty"
    empty.mkdir()
    argv = [a.format(folder=folder, empty=empty) for a in argv]
    rc = main(["batch", *argv, "--out", str(tmp_path / "out"), "--log-level", "error"])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert len(err.splitlines()) == 1 and needle in err
    assert not (tmp_path / "out" / "summary.csv").exists()


def test_a_bad_scenario_file_stops_the_batch_before_any_run(folder, tmp_path, capsys):
    """An invalid file in the folder is one error naming the file and key; nothing runs."""
    (folder / "c-bad.toml").write_text(FLAT.replace("duration_s = 2.0", "duration_s = -1.0"))
    rc = main(["batch", str(folder), "--supervisor", "none", "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "c-bad.toml" in err and "duration_s" in err
    assert not (tmp_path / "out" / "summary.csv").exists()
