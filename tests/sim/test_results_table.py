"""sim.results_table: the Markdown table, the document update and the CLI's input errors."""

from pathlib import Path

import pytest

from sim.results_table import BEGIN, END, main, markdown, replace_table, run_one


def test_update_replaces_only_the_marked_table(tmp_path: Path) -> None:
    """--update rewrites the rows between the markers and keeps the prose around them."""
    doc = tmp_path / "results.md"
    doc.write_text(f"# Results\nintro\n{BEGIN}\nold table\n{END}\noutro\n")
    flat = Path(__file__).resolve().parents[2] / "sim" / "scenarios" / "faults-flat.toml"
    assert main([str(flat), "--modes", "none", "--update", str(doc)]) == 0
    text = doc.read_text()
    assert text.startswith("# Results\nintro\n") and text.endswith(f"{END}\noutro\n")
    assert "old table" not in text and "| faults-flat | none | no | - |" in text


def test_markdown_rows_carry_every_column() -> None:
    """A turnover row shows its kind, margin, restricted time and distance."""
    row = {
        "scenario": "s",
        "mode": "paper",
        "turnover": True,
        "turnover_kind": "roll_right",
        "min_margin": -0.0123,
        "restricted_s": 1.25,
        "distance_m": 3.456,
    }
    assert (
        markdown([row]).splitlines()[-1] == "| s | paper | yes | roll_right | -0.012 | 1.2 | 3.46 |"
    )


def test_missing_markers_and_bad_input_are_usage_errors(tmp_path: Path, capsys) -> None:
    """A document without markers, an unknown mode or a missing file exit 2 with one line."""
    doc = tmp_path / "plain.md"
    doc.write_text("no markers\n")
    assert main(["--update", str(doc)]) == 2
    assert main(["--modes", "fast"]) == 2
    assert main([str(tmp_path / "nope.toml")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 3 and "markers" in err[0] and "fast" in err[1] and "nope.toml" in err[2]
    with pytest.raises(ValueError):
        replace_table("text", "rows")


def test_run_one_reports_the_table_columns() -> None:
    """One run gives the scenario, mode and the report's outcome columns."""
    flat = Path(__file__).resolve().parents[2] / "sim" / "scenarios" / "faults-flat.toml"
    row = run_one(flat, "none")
    assert row["scenario"] == "faults-flat" and row["mode"] == "none"
    assert row["turnover"] is False and row["restricted_s"] == 0.0 and row["distance_m"] > 1.0
