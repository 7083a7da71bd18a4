"""`python -m bench` on its tiny configuration writes valid JSON with every required key.

Benchmarks are not tests: nothing here looks at a figure's value, only at the file's shape.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from bench.results import REQUIRED, missing_keys, rows, table_markdown

pytestmark = pytest.mark.e2e  # real processes over 127.0.0.1


def test_quick_bench_writes_every_key(tmp_path: Path) -> None:
    """`--quick` runs every section (real MAS and RCS processes included) and writes a results
    file in which every required key is a number and the machine a string."""
    out = tmp_path / "results.json"
    p = subprocess.run(
        [sys.executable, "-m", "bench", "--quick", "--out", str(out)],
        check=False,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 0, p.stderr[-2000:]
    res = json.loads(out.read_text())  # strict JSON: no NaN
    assert missing_keys(res) == []
    assert res["quick"] is True and res["safety"]["runs"] > 0
    assert "vision ratio 320x240" in p.stdout  # the table


def test_only_reruns_one_section_and_keeps_the_rest(tmp_path: Path) -> None:
    """`--only KEY` updates that section's keys and leaves the other keys of the file alone."""
    out = tmp_path / "results.json"
    old = {"machine": "old", "sim_speed_x": 1.0, "safety": {"runs": 7}, "notes": {}}
    out.write_text(json.dumps(old))
    p = subprocess.run(
        [sys.executable, "-m", "bench", "--quick", "--only", "supervisor_us", "--out", str(out)],
        check=False,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert p.returncode == 1  # other required keys are still missing: said, not hidden
    res = json.loads(out.read_text())
    assert res["sim_speed_x"] == 1.0 and res["safety"] == {"runs": 7}
    assert isinstance(res["supervisor_us"], float) and res["machine"] != "old"
    assert "missing or non-numeric keys" in p.stderr


def test_missing_and_non_numeric_keys_are_named() -> None:
    """A results file with a NaN, a string or an absent key names each of them."""
    res: dict[str, object] = {"machine": "m", "supervisor_us": float("nan"), "sim_speed_x": "9"}
    missing = missing_keys(res)
    assert "supervisor_us" in missing and "sim_speed_x" in missing
    assert "safety.full.turnovers" in missing and "machine" not in missing
    assert len(missing) == len(REQUIRED)


def test_table_marks_each_target() -> None:
    """The table says which targets are met and which are not."""
    res = {"machine": "m", "supervisor_us": 150.0, "terrain_update_us": 500.0}
    table = {r[0]: r[3] for r in rows(res)}
    assert table["supervisor step, full [us]"] == "NO"
    assert table["terrain update, full [us]"] == "yes"
    assert table["vision ratio 320x240"] == "-"  # not measured
    assert table_markdown(res).count("\n|") == len(rows(res)) + 1  # separator + one per row


def test_sim_speed_section_reports_the_speed_bench(monkeypatch: pytest.MonkeyPatch) -> None:
    """The sim_speed section reports bench.sim_speed's figure, asked with the configuration's
    quick flag, and names its per-scenario speeds in the note."""
    from bench import sim_speed, suite

    asked: list[bool] = []

    def run(quick: bool = False) -> dict[str, object]:
        asked.append(quick)
        return {"sim_speed_x": 42.0, "scenarios": {"path2": {"speed_x": 41.0}}}

    monkeypatch.setattr(sim_speed, "run", run)
    figs, notes = suite.sim_speed(suite.Config.quick_config())
    assert (
        figs["sim_speed_x"] == 42.0 and figs["sim_speed"]["scenarios"]["path2"]["speed_x"] == 41.0
    )
    assert asked == [True] and "path2 41.0x" in notes["sim_speed_x"]
