"""Recorder crash safety: write cycles in a child process, kill -9 it, count lost cycles.

    python -m bench.recorder_crash --runs 100 --out out/recorder_crash.json

Each run starts a child that records cycles (4 channels, a few hundred bytes each, like the
daemons' terrain/decision/command/force records) and, before encoding each cycle, stores its
number in a progress file (page cache survives SIGKILL). The parent kills the child with
SIGKILL at a random moment, then reads the recording. ``lost`` = cycles started minus cycles
complete in the file; the recorder promises ``lost <= 1`` and a readable file.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import signal
import subprocess
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from common.files import atomic_write_json
from common.recorder import Recorder, read_records

CHANNELS = ("/mas/terrain", "/rcs/decision", "/rcs/command", "/rcs/force")


def cycle_message(k: int, channel: str) -> dict[str, object]:
    return {
        "cycle": k,
        "channel": channel,
        "samples": [[0.1 * i, 0.01 * k, -0.02 * i, i % 3] for i in range(8)],
        "note": "x" * 120,
    }


def child(path: str, progress: str) -> None:
    """Record cycles as fast as a 1 ms cadence allows until killed."""
    fd = os.open(progress, os.O_RDWR | os.O_CREAT, 0o644)
    rec = Recorder(path, fsync_interval_s=None)
    os.pwrite(fd, b"READY   ", 0)
    k = 0
    while True:
        os.pwrite(fd, f"{k:<8d}".encode(), 0)  # "cycle k started", before any of its bytes
        t_ns = time.time_ns()
        for ch in CHANNELS:
            rec.write(ch, t_ns, cycle_message(k, ch))
        rec.flush()
        k += 1
        time.sleep(0.001)


@dataclass
class RunResult:
    started: int  # cycles the child began (the last may be incomplete)
    complete: int  # cycles with every channel in the file
    partial: int  # messages of an incomplete last cycle
    lost: int
    contiguous: bool


def run_once(workdir: Path, kill_after_s: float) -> RunResult:
    path, progress = workdir / "crash.mcap", workdir / "progress"
    for p in (path, progress):
        p.unlink(missing_ok=True)
    proc = subprocess.Popen(
        [sys.executable, "-m", "bench.recorder_crash", "--child", str(path), str(progress)],
        cwd=Path(__file__).resolve().parent.parent,
    )
    try:
        deadline = time.monotonic() + 30
        while not (progress.exists() and progress.read_bytes().strip()):
            if time.monotonic() > deadline or proc.poll() is not None:
                raise RuntimeError("recorder child did not start")
            time.sleep(0.005)
        time.sleep(kill_after_s)
        os.kill(proc.pid, signal.SIGKILL)
    finally:
        proc.wait()
    mark = progress.read_bytes().strip()
    started = 0 if mark == b"READY" else int(mark) + 1
    by_cycle: dict[int, set[str]] = {}
    order: list[int] = []
    for channel, _t, msg in read_records(path):
        k = int(msg["cycle"])
        by_cycle.setdefault(k, set()).add(channel)
        if not order or order[-1] != k:
            order.append(k)
    complete = sum(1 for chans in by_cycle.values() if len(chans) == len(CHANNELS))
    partial = sum(len(c) for c in by_cycle.values() if len(c) < len(CHANNELS))
    return RunResult(
        started=started,
        complete=complete,
        partial=partial,
        lost=started - complete,
        contiguous=order == list(range(len(order))),
    )


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=50)
    ap.add_argument("--out", default="out/recorder_crash.json")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--child", nargs=2, metavar=("MCAP", "PROGRESS"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(*args.child)
        return 0
    rng = random.Random(args.seed)
    work = Path(args.out).parent / "recorder_crash_work"
    work.mkdir(parents=True, exist_ok=True)
    results = [run_once(work, rng.uniform(0.02, 0.3)) for _ in range(args.runs)]
    summary = {
        "benchmark": "recorder_crash",
        "runs": len(results),
        "max_lost_cycles": max(r.lost for r in results),
        "runs_losing_one_cycle": sum(r.lost == 1 for r in results),
        "runs_with_partial_last_cycle": sum(r.partial > 0 for r in results),
        "all_contiguous": all(r.contiguous for r in results),
        "mean_cycles_started": sum(r.started for r in results) / len(results),
        "results": [asdict(r) for r in results],
    }
    atomic_write_json(args.out, summary)
    print(json.dumps({k: v for k, v in summary.items() if k != "results"}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
