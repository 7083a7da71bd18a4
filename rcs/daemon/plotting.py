"""Recordings -> the simulator's plots (sim.plots: the Fig. 22/23 panels and the path).

``load_run_record(rcs_log, mas_log)`` reads the RCS's ``rcs/cycle`` messages (and ``rcs/meta``)
and, when given, the MAS's ``mas/cycle`` messages, and builds a sim.record.RunRecord
(rcs.daemon.cycle_record.run_record). ``write_run_plots`` draws ``signals.png`` always and
``path.png`` when the record has the vehicle's path (from the MAS's truth) and the terrain is
known (the scenario).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from common.cli import UsageError
from common.recorder import RecorderError, read_records
from rcs.daemon.cycle_record import CHANNEL, MAS_CHANNEL, META_CHANNEL, run_record
from sim.heightmap import Heightmap
from sim.record import RunRecord


def _read(path: str | Path, channel: str) -> list[dict[str, Any]]:
    try:
        return [m for _, _, m in read_records(path, channel=channel)]
    except RecorderError as e:
        raise UsageError(str(e)) from None


def load_run_record(
    rcs_log: str | Path, mas_log: str | Path | None = None
) -> tuple[RunRecord, dict[str, Any]]:
    """The RunRecord of a recorded run and the RCS recording's metadata."""
    metas = _read(rcs_log, META_CHANNEL)
    meta: dict[str, Any] = dict(metas[0]) if metas else {}
    rcs_msgs = _read(rcs_log, CHANNEL)
    if not rcs_msgs:
        raise UsageError(
            f"{rcs_log}: no {CHANNEL} messages; pass a recording made with rcs ... --record"
        )
    mas_msgs = _read(mas_log, MAS_CHANNEL) if mas_log is not None else None
    if mas_log is not None and not mas_msgs:
        raise UsageError(
            f"{mas_log}: no {MAS_CHANNEL} messages; pass a recording made with mas run --record"
        )
    d_tr = meta.get("d_tr_m", 0.68)
    fields = {
        k: meta[k]
        for k in ("scenario", "supervisor", "cycle_period_s", "cg_height_m", "seed")
        if k in meta
    }
    record = run_record(
        rcs_msgs,
        mas_msgs,
        d_tr_m=float(d_tr) if isinstance(d_tr, (int, float)) else 0.68,
        **fields,
    )
    return record, meta


def has_path(record: RunRecord) -> bool:
    return bool(len(record)) and bool(np.isfinite(record["x_m"]).any())


def write_run_plots(
    record: RunRecord, terrain: Heightmap | None, out_dir: str | Path
) -> tuple[list[Path], str | None]:
    """The plots that the record supports; the second item says what was left out and why."""
    from sim.plots import plot_path, plot_signals

    d = Path(out_dir)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise UsageError(f"cannot create {d}: {e.strerror}; choose a writable --out") from None
    out = [plot_signals(record, d / "signals.png")]
    if not has_path(record):
        return out, "no path.png: the recording has no vehicle truth (give the MAS recording)"
    if terrain is None:
        return out, "no path.png: the terrain is unknown (give --scenario)"
    out.append(plot_path(record, terrain, d / "path.png"))
    return out, None
