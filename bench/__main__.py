"""``make bench``: run every benchmark, write ``bench/results.json``, print the table.

    python -m bench [--quick] [--only KEY ...] [--out PATH] [--table-only] [--pretty]

Sections (``--only`` takes a section or a results key): ``timings`` (vision, supervisor_us,
terrain_update_us: in-process, interleaved repeats), ``loopback`` (mas_cycle_compute_ms_p99 and
loopback: the real MAS and RCS processes at T_s = 20 ms), ``sim_speed`` (sim_speed_x) and
``safety`` (the random scenario families in virtual time, on every core). With ``--only`` the
other keys of an existing results file are kept. ``--quick`` is a tiny configuration for smoke
tests: its figures mean nothing, so it writes ``out/bench-quick.json`` unless ``--out`` says
otherwise (the committed ``bench/results.json`` is a full run's). A full run takes about 10
minutes; ``--quick`` about a minute.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from bench import suite
from bench.results import load_avg, machine, missing_keys, print_table, table_markdown
from common.files import atomic_write_text

DEFAULT_OUT = Path(__file__).resolve().parent / "results.json"
QUICK_OUT = Path(__file__).resolve().parents[1] / "out" / "bench-quick.json"


def _merge(into: dict[str, Any], new: dict[str, Any]) -> None:
    # a section returns every key it owns, whole: no stale sub-key of an older run survives
    into.update(new)


def _sections(only: list[str] | None) -> list[str]:
    if not only:
        return list(suite.SECTIONS)
    out: list[str] = []
    for key in only:
        sec = suite.KEY_TO_SECTION.get(key.split(".")[0])
        if sec is None:
            known = ", ".join(sorted(suite.KEY_TO_SECTION))
            raise SystemExit(f"python -m bench: error: --only {key}: unknown; use one of {known}")
        if sec not in out:
            out.append(sec)
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m bench", description=__doc__)
    ap.add_argument("--quick", action="store_true", help="tiny configuration (smoke test)")
    ap.add_argument("--only", action="append", metavar="KEY", help="run only this section")
    ap.add_argument(
        "--out",
        type=Path,
        help="results file (JSON); default bench/results.json, with --quick out/bench-quick.json",
    )
    ap.add_argument(
        "--table-only", action="store_true", help="print the table of --out; run nothing"
    )
    ap.add_argument(
        "--pretty",
        action="store_true",
        help="print a coloured terminal table instead of the Markdown one (docs/benchmarks.md)",
    )
    args = ap.parse_args(argv)
    if args.out is None:
        args.out = QUICK_OUT if args.quick else DEFAULT_OUT
    from common.logs import configure

    configure("json", "warning")  # stdout is the table's
    if args.table_only:
        results = json.loads(args.out.read_text())
    else:
        sections = _sections(args.only)
        cfg = suite.Config.quick_config() if args.quick else suite.Config()
        results = {}
        if args.only and args.out.exists():
            try:
                results = json.loads(args.out.read_text())
            except ValueError:
                results = {}
        text, info = machine()
        results.update(machine=text, machine_info=info, quick=args.quick)
        notes = results.setdefault("notes", {})
        times = results.setdefault("section_wall_s", {})
        ended = results.setdefault("section_utc", {})  # with --only, sections differ in age
        for name in sections:
            t0 = time.perf_counter()
            print(f"bench: {name} ...", file=sys.stderr, flush=True)
            figs, sec_notes = suite.SECTIONS[name](cfg)
            _merge(results, figs)
            notes.update(sec_notes)
            times[name] = round(time.perf_counter() - t0, 1)
            ended[name] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        results["load_avg_end"] = load_avg()
        results["written_utc"] = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        args.out.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(args.out, json.dumps(results, indent=1, allow_nan=False) + "\n")
    if args.pretty:
        print_table(results)
    else:  # the table docs/benchmarks.md and the README's Performance section carry
        print(table_markdown(results))
    missing = missing_keys(results)
    if missing:
        print(f"bench: missing or non-numeric keys: {', '.join(missing)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
