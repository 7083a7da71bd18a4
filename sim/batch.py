"""Batch runs: many scenarios x supervisor modes through the virtual-time runner.

The pieces of ``python -m sim batch`` that do no I/O: the job list (a folder's scenario files or
a seeded random family, each with every mode), one job run (in a worker process: a job holds
only plain, picklable data and builds its scenario there), and the summary rows and CSV text.
The command (sim/commands/batch.py) adds the process pool, the progress bar and the files.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sim.families import tables
from sim.runner import RunOptions, run_scenario
from sim.scenario import load_scenario, scenario_from_mapping

# the summary's columns, in order (the CSV header and the printed table)
COLUMNS = (
    "scenario",
    "mode",
    "turnover",
    "kind",
    "min_margin",
    "restricted_s",
    "distance_m",
    "end_reason",
    "report",
)


@dataclass(frozen=True)
class Job:
    """One run: a scenario (a file, or a family member's table) under one supervisor mode."""

    index: int  # position in the batch: the summary keeps this order
    label: str  # names the run's report file: <label>__<mode>.json
    mode: str
    envelope: bool
    render: bool
    path: str | None = None  # a scenario file ...
    table: dict[str, Any] | None = None  # ... or a generated scenario table


def scenario_files(folder: Path) -> list[Path]:
    """The scenario files of a folder (``*.toml``, not recursive), sorted by name."""
    return sorted(p for p in folder.glob("*.toml") if p.is_file())


def plan(
    *,
    files: list[Path] | None = None,
    family: tuple[str, int, int] | None = None,
    modes: tuple[str, ...],
    envelope: bool = False,
    render: bool = True,
) -> list[Job]:
    """Every scenario with every mode, scenario-major. ``family`` is (name, seed, count)."""
    sources: list[tuple[str, str | None, dict[str, Any] | None]] = []
    if files is not None:
        sources += [(p.stem, str(p), None) for p in files]
    if family is not None:
        name, seed, count = family
        sources += [(str(t["name"]), None, t) for t in tables(name, seed, count)]
    jobs: list[Job] = []
    for label, path, table in sources:
        for mode in modes:
            jobs.append(Job(len(jobs), label, mode, envelope, render, path, table))
    return jobs


def run_job(job: Job) -> tuple[int, dict[str, Any]]:
    """Run one job to its end: (job.index, the run's report). A run that fails with an error
    (a bug, not an outcome) gives a report with ``end_reason`` "error" and the message, so one
    bad run does not lose the batch."""
    try:
        if job.path is not None:
            scenario = load_scenario(job.path)
        else:
            assert job.table is not None
            name = str(job.table["name"])
            scenario = scenario_from_mapping(job.table, source=f"<{name}>", default_name=name)
        opts = RunOptions(supervisor=job.mode, envelope=job.envelope, render=job.render)
        report = run_scenario(scenario, opts).report
    except Exception as e:  # reported per run; the batch goes on
        report = {
            "scenario": job.label,
            "supervisor": job.mode,
            "turnover": None,
            "turnover_kind": None,
            "min_margin": None,
            "restricted_s": None,
            "distance_m": None,
            "end_reason": "error",
            "error": f"{type(e).__name__}: {e}",
        }
    return job.index, report


def report_name(job: Job) -> str:
    return f"{job.label}__{job.mode}.json"


def summary_row(job: Job, report: dict[str, Any]) -> dict[str, Any]:
    """One summary row from a run's report."""
    return {
        "scenario": report.get("scenario", job.label),
        "mode": job.mode,
        "turnover": report.get("turnover"),
        "kind": report.get("turnover_kind"),
        "min_margin": report.get("min_margin"),
        "restricted_s": report.get("restricted_s"),
        "distance_m": report.get("distance_m"),
        "end_reason": report.get("end_reason"),
        "report": report_name(job),
    }


def cell(value: Any) -> str:
    """A value as the CSV and the printed table show it (empty for none)."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    return str(value)  # floats as the report has them (already rounded)


def csv_text(rows: list[dict[str, Any]]) -> str:
    """The summary as CSV: a header of COLUMNS, one line per run; empty cells for none."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS)
    for r in rows:
        w.writerow([cell(r.get(c)) for c in COLUMNS])
    return buf.getvalue()
