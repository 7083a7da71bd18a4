"""``python -m sim batch DIR_OR_FAMILY [--family hazardous|benign --seed S --count N]
--supervisor MODE[,MODE...] [--envelope on|off] [--render on|off] [--out DIR] [--jobs N]``

Runs every scenario of a folder (``*.toml``) or of a seeded random family (sim.families) under
every listed supervisor mode through the virtual-time runner, in ``--jobs`` worker processes,
with a progress bar. Writes one report per run (``OUT/<scenario>__<mode>.json``, the
``python -m sim run`` report) and the summary ``OUT/summary.csv``, and prints the summary.

Exit 0 when every run completed (whatever happened to the vehicles), 1 when a run failed with
an error (its row says so), 2 for bad arguments, 130 when interrupted (finished runs are kept).
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import sys
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from common.cli import EXIT_FAIL, EXIT_INTERRUPTED, EXIT_OK, UsageError, add_log_format
from common.files import atomic_write_text
from common.logs import configure
from rcs.supervisor import MODES
from sim.batch import (
    COLUMNS,
    Job,
    cell,
    csv_text,
    plan,
    report_name,
    run_job,
    scenario_files,
    summary_row,
)
from sim.families import FAMILIES
from sim.report import write_report
from sim.scenario import load_scenario

_MAX_COUNT = 10000


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "source",
        nargs="?",
        metavar="DIR_OR_FAMILY",
        help=f"a folder of scenario .toml files, or a family name ({', '.join(FAMILIES)})",
    )
    parser.add_argument("--family", help=f"a random family instead: {', '.join(FAMILIES)}")
    parser.add_argument("--seed", type=int, default=0, help="family seed (default 0)")
    parser.add_argument("--count", type=int, default=20, help="family members (default 20)")
    parser.add_argument(
        "--supervisor",
        required=True,
        metavar="MODE[,MODE...]",
        help=f"comma-separated supervisor modes: {', '.join(MODES)}",
    )
    parser.add_argument(
        "--envelope", choices=("off", "on"), default="off", help="the robot-side envelope"
    )
    parser.add_argument(
        "--render",
        choices=("on", "off"),
        default="on",
        help="camera rendering and vision (off: no camera frames at all, for quick `none` runs)",
    )
    parser.add_argument("--out", default="out/batch", help="output folder (default out/batch)")
    parser.add_argument(
        "--jobs",
        type=int,
        default=min(2, os.cpu_count() or 1),
        help="worker processes (default min(2, CPUs))",
    )
    add_log_format(parser)


def _modes(text: str) -> tuple[str, ...]:
    modes = tuple(m.strip() for m in text.split(",") if m.strip())
    bad = [m for m in modes if m not in MODES]
    if not modes or bad:
        raise UsageError(
            f"--supervisor: unknown mode {', '.join(bad) or repr(text)}; "
            f"use a comma-separated list of {', '.join(MODES)}"
        )
    return tuple(dict.fromkeys(modes))  # each once, in the order given


def jobs_from(args: argparse.Namespace) -> list[Job]:
    """The batch's jobs from the arguments; UsageError (one line) for bad ones."""
    modes = _modes(args.supervisor)
    if not 1 <= args.jobs <= 64:
        raise UsageError(f"--jobs must be within 1..64, got {args.jobs}")
    family = args.family
    source = args.source
    if source is not None and family is None and source in FAMILIES and not Path(source).is_dir():
        family, source = source, None
    if family is not None and source is not None:
        raise UsageError("give a scenario folder or --family, not both")
    envelope, render = args.envelope == "on", args.render == "on"
    if family is not None:
        if family not in FAMILIES:
            raise UsageError(f"--family: expected one of {', '.join(FAMILIES)}, got {family!r}")
        if args.seed < 0 or not 0 < args.count <= _MAX_COUNT:
            raise UsageError(f"--seed must be >= 0 and --count within 1..{_MAX_COUNT}")
        return plan(
            family=(family, args.seed, args.count), modes=modes, envelope=envelope, render=render
        )
    if source is None:
        raise UsageError(
            f"no scenarios: give a folder of .toml files or a family ({', '.join(FAMILIES)})"
        )
    folder = Path(source)
    if not folder.is_dir():
        raise UsageError(
            f"{source}: not a folder (nor a family name); give a folder of scenario .toml files "
            f"or one of {', '.join(FAMILIES)}"
        )
    files = scenario_files(folder)
    if not files:
        raise UsageError(f"{source}: no .toml scenario files in this folder")
    for f in files:
        load_scenario(f)  # every file is valid before any run starts (ConfigError: one line)
    return plan(files=files, modes=modes, envelope=envelope, render=render)


def _results(jobs: list[Job], workers: int) -> Any:
    """(index, report) per job as they finish: in this process, or in a pool of workers."""
    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            yield run_job(job)
        return
    # spawn: fresh workers that inherit no threads or locks (the progress bar runs a thread)
    ctx = multiprocessing.get_context("spawn")
    with ctx.Pool(min(workers, len(jobs))) as pool:
        yield from pool.imap_unordered(run_job, jobs, chunksize=1)


def _print_table(console: Console, rows: list[dict[str, Any]]) -> None:
    table = Table(title="sim batch", show_lines=False)
    shown = [c for c in COLUMNS if c != "report"]
    for c in shown:
        table.add_column(c, justify="left" if c in ("scenario", "mode", "kind") else "right")
    for r in rows:
        table.add_row(*(cell(r.get(c)) for c in shown))
    console.print(table)


def run(args: argparse.Namespace) -> int:
    configure(args.log_format, args.log_level)
    jobs = jobs_from(args)
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(f"--out {args.out}: cannot create the folder ({e.strerror})") from e
    rows: dict[int, dict[str, Any]] = {}
    interrupted = False
    err = Console(stderr=True)
    progress = Progress(
        TextColumn("[bold]sim batch"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TextColumn("{task.description}"),
        console=err,
        transient=False,
    )
    try:
        with progress:
            task = progress.add_task("", total=len(jobs))
            for index, report in _results(jobs, args.jobs):
                job = jobs[index]
                write_report(out / report_name(job), report)
                rows[index] = summary_row(job, report)
                progress.update(task, advance=1, description=f"{job.label} / {job.mode}")
    except KeyboardInterrupt:
        interrupted = True
    ordered = [rows[i] for i in sorted(rows)]
    atomic_write_text(out / "summary.csv", csv_text(ordered))
    # a pipe or a file gets the whole table, not one squeezed to 80 columns
    _print_table(Console() if sys.stdout.isatty() else Console(width=160), ordered)
    print(f"summary: {out / 'summary.csv'} ({len(ordered)} of {len(jobs)} runs)")
    if interrupted:
        print("python -m sim batch: interrupted; finished runs written", file=sys.stderr)
        return EXIT_INTERRUPTED
    if any(r["end_reason"] == "error" for r in ordered):
        print(
            "python -m sim batch: some runs failed with an error (see their rows)", file=sys.stderr
        )
        return EXIT_FAIL
    return EXIT_OK
