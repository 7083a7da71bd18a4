"""The scenario library x supervisor mode table (docs/results.md, tests/integration).

``python -m sim.results_table [--jobs N] [--markdown OUT.md] [--json OUT.json] [--update DOC.md]
[SCENARIO ...]`` runs every shipped scenario (or the ones given) in every mode with the envelope
off, in virtual time with rendering and vision on, and prints the table: turnover, kind,
min_margin, restricted_s, distance_m. ``--update docs/results.md`` rewrites the table between
the document's BEGIN/END markers: the numbers in docs/results.md come from here.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from common.config import ConfigError
from common.files import atomic_write_json, atomic_write_text
from rcs.supervisor import MODES
from sim.runner import RunOptions, run_scenario
from sim.scenario import load_scenario

SCENARIOS_DIR = Path(__file__).resolve().parent / "scenarios"
BEGIN = "<!-- results-table:begin (python -m sim.results_table --update docs/results.md) -->"
END = "<!-- results-table:end -->"
COLUMNS = ("turnover", "turnover_kind", "min_margin", "restricted_s", "distance_m")


def shipped_scenarios() -> list[Path]:
    """The scenario library, in name order."""
    return sorted(SCENARIOS_DIR.glob("*.toml"))


def run_one(path: Path, mode: str, render: bool = True) -> dict[str, Any]:
    """One row: the run's report fields of COLUMNS plus scenario, mode and durations."""
    scenario = load_scenario(path)
    rep = run_scenario(scenario, RunOptions(supervisor=mode, envelope=False, render=render)).report
    row: dict[str, Any] = {"scenario": path.stem, "mode": mode}
    row.update({k: rep[k] for k in COLUMNS})
    row["duration_s"] = rep["duration_s"]
    row["scenario_duration_s"] = rep["scenario_duration_s"]
    return row


def _run_pair(pair: tuple[str, str]) -> dict[str, Any]:
    return run_one(Path(pair[0]), pair[1])


def table(
    paths: Iterable[Path], modes: Sequence[str] = MODES, jobs: int = 1
) -> list[dict[str, Any]]:
    """Every (scenario, mode) row, scenario-major, in ``jobs`` processes."""
    pairs = [(str(p), m) for p in paths for m in modes]
    if jobs <= 1:
        return [_run_pair(p) for p in pairs]
    with ProcessPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(_run_pair, pairs))


def markdown(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as a Markdown table."""
    head = "| scenario | mode | turnover | kind | min_margin (g) | restricted_s | distance_m |"
    lines = [head, "|---|---|---|---|---:|---:|---:|"]
    for r in rows:
        margin = "" if r["min_margin"] is None else f"{r['min_margin']:.3f}"
        lines.append(
            f"| {r['scenario']} | {r['mode']} | {'yes' if r['turnover'] else 'no'} "
            f"| {r['turnover_kind'] or '-'} | {margin} | {r['restricted_s']:.1f} "
            f"| {r['distance_m']:.2f} |"
        )
    return "\n".join(lines) + "\n"


def replace_table(doc: str, text: str) -> str:
    """``doc`` with the part between the BEGIN and END markers replaced by ``text``."""
    i, j = doc.find(BEGIN), doc.find(END)
    if i < 0 or j < i:
        raise ValueError("no results-table markers")
    return doc[: i + len(BEGIN)] + "\n" + text + doc[j:]


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m sim.results_table", description=__doc__)
    parser.add_argument("scenarios", nargs="*", help="scenario files (default: the library)")
    parser.add_argument("--modes", default=",".join(MODES), help="comma-separated modes")
    parser.add_argument("--jobs", type=int, default=1, help="worker processes")
    parser.add_argument("--markdown", help="also write the Markdown table here")
    parser.add_argument("--json", help="also write the rows as JSON here")
    parser.add_argument("--update", help="rewrite the table between the markers of this document")
    args = parser.parse_args(argv)
    modes = [m for m in args.modes.split(",") if m]
    bad = [m for m in modes if m not in MODES]
    if bad:
        print(f"--modes: unknown mode {bad[0]!r}; choose from {', '.join(MODES)}", file=sys.stderr)
        return 2
    paths = [Path(s) for s in args.scenarios] or shipped_scenarios()
    doc = None
    if args.update:
        try:
            doc = Path(args.update).read_text()
            replace_table(doc, "")
        except (OSError, ValueError) as e:
            print(f"--update {args.update}: {e}; add the lines {BEGIN} and {END}", file=sys.stderr)
            return 2
    missing = [p for p in paths if not p.is_file()]
    if missing:
        print(f"{missing[0]}: no such scenario file; give a .toml path", file=sys.stderr)
        return 2
    try:
        for p in paths:
            load_scenario(p)  # check them all before running any
    except ConfigError as e:
        print(e, file=sys.stderr)
        return 2
    rows = table(paths, modes, max(1, args.jobs))
    text = markdown(rows)
    print(text, end="")
    if args.markdown:
        atomic_write_text(args.markdown, text)
    if args.json:
        atomic_write_json(args.json, rows)
    if args.update and doc is not None:
        atomic_write_text(args.update, replace_table(doc, text))
    return 0


if __name__ == "__main__":
    sys.exit(main())
