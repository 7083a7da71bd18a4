"""Plots of a run in the style of the paper's Fig. 21-23 (matplotlib, Agg, imported lazily).

``write_plots(record, terrain, out_dir)`` writes:

- ``signals.png``: (a) terrain roll and pitch at D_tr ahead (the supervisor's prediction where the
  runner has one, and the truth); (b) v, v_cmd, v_d and omega, omega_cmd, omega_lb, omega_ub;
  (c) and (d) joystick position and spring parameters on the v (Y) and omega (X) axes;
- ``path.png``: the path over the shaded heightmap, restricted segments highlighted (Fig. 21),
  with the start, the end and any turnover marked.
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from common.files import atomic_write_bytes
from sim.heightmap import Heightmap
from sim.record import RunRecord


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig: Any, path: Path, dpi: int) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    atomic_write_bytes(path, buf.getvalue())
    return path


def plot_signals(record: RunRecord, path: str | Path, *, dpi: int = 90) -> Path:
    """The Fig. 22/23 panels for one run."""
    plt = _pyplot()
    t = record["t_s"]
    deg = np.degrees
    fig, ax = plt.subplots(5, 1, figsize=(7.5, 10.5), sharex=True)
    title = f"{record.meta.get('scenario', '')}  supervisor={record.meta.get('supervisor', '')}"
    fig.suptitle(f"{title}  h={record.meta.get('cg_height_m', '?')} m")
    a = ax[0]
    a.plot(t, deg(record["pred_roll_rad"]), "C0", label="roll predicted")
    a.plot(t, deg(record["pred_pitch_rad"]), "C1", label="pitch predicted")
    a.plot(t, deg(record["true_roll_dtr_rad"]), "C0--", lw=1, label="roll true")
    a.plot(t, deg(record["true_pitch_dtr_rad"]), "C1--", lw=1, label="pitch true")
    a.set_ylabel("deg at D_tr")
    a.set_title("(a) terrain at D_tr ahead", fontsize=9, loc="left")
    a = ax[1]
    a.plot(t, record["v_mps"], "k", label="v")
    a.plot(t, record["v_cmd_mps"], "C0--", label="v_cmd")
    a.plot(t, record["v_d_mps"], "C3:", label="v_d")
    a.set_ylabel("m/s")
    a.set_title("(b) translational velocity", fontsize=9, loc="left")
    a = ax[2]
    a.plot(t, deg(record["omega_rad_s"]), "k", label="omega")
    a.plot(t, deg(record["omega_cmd_rad_s"]), "C0--", label="omega_cmd")
    a.plot(t, deg(record["omega_lb_rad_s"]), "C2:", label="omega_lb")
    a.plot(t, deg(record["omega_ub_rad_s"]), "C3:", label="omega_ub")
    a.set_ylabel("deg/s")
    a.set_title("(b) rotational velocity", fontsize=9, loc="left")
    for a, axis, name in (
        (ax[3], "y", "(c) joystick Y (v)"),
        (ax[4], "x", "(d) joystick X (omega)"),
    ):
        a.plot(t, record[f"joy_{axis}"], "k", label="position")
        a.plot(t, record[f"ff_{axis}_center"], "C1--", label="q_offset")
        a.plot(t, record[f"ff_{axis}_deadband"], "C2:", label="W_DB")
        a.set_ylabel("DX units")
        a.set_ylim(-11_000, 11_000)
        a.set_title(name, fontsize=9, loc="left")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(fontsize=7, loc="upper right", ncol=4)
        _shade(a, t, record)
    ax[-1].set_xlabel("time [s]")
    fig.tight_layout()
    out = _save(fig, Path(path), dpi)
    plt.close(fig)
    return out


def _shade(ax: Any, t: np.ndarray, record: RunRecord) -> None:
    """Grey bands where the supervisor restricted the command; a red line at a turnover."""
    restricted = record["restricted"]
    ts = record.cycle_period_s
    for i in np.nonzero(restricted)[0]:
        ax.axvspan(t[i], t[i] + ts, color="0.85", lw=0, zorder=0)
    margin = np.fmin.reduce(
        [
            record[f"margin_{k}"]
            for k in ("pitch_backward", "pitch_forward", "roll_right", "roll_left")
        ]
    )
    tipped = np.nonzero(margin < 0)[0]
    if tipped.size:
        ax.axvline(t[tipped[0]], color="C3", lw=1.5)


def plot_path(record: RunRecord, terrain: Heightmap, path: str | Path, *, dpi: int = 90) -> Path:
    """The path over the shaded heightmap; restricted segments drawn thick (like Fig. 21)."""
    plt = _pyplot()
    x, y = record["x_m"], record["y_m"]
    x0, x1, y0, y1 = terrain.extent_m
    margin = 1.0
    lo_x, hi_x = float(np.nanmin(x)) - margin, float(np.nanmax(x)) + margin
    lo_y, hi_y = float(np.nanmin(y)) - margin, float(np.nanmax(y)) + margin
    # keep the picture from becoming a thin strip: the short side at least half the long one
    for lo, hi, other in ((lo_x, hi_x, hi_y - lo_y), (lo_y, hi_y, hi_x - lo_x)):
        grow = max(0.0, 0.5 * other - (hi - lo)) / 2
        if lo is lo_x:
            lo_x, hi_x = lo - grow, hi + grow
        else:
            lo_y, hi_y = lo - grow, hi + grow
    lo_x, hi_x = max(x0, lo_x), min(x1, hi_x)
    lo_y, hi_y = max(y0, lo_y), min(y1, hi_y)
    res = terrain.resolution_m
    ix = slice(int((lo_x - x0) / res), math.ceil((hi_x - x0) / res) + 1)
    iy = slice(int((lo_y - y0) / res), math.ceil((hi_y - y0) / res) + 1)
    h = terrain.heights_m[iy, ix]
    extent = (
        x0 + ix.start * res,
        x0 + (ix.start + h.shape[1] - 1) * res,
        y0 + iy.start * res,
        y0 + (iy.start + h.shape[0] - 1) * res,
    )
    from matplotlib.colors import LightSource, Normalize

    span = max(extent[1] - extent[0], extent[3] - extent[2])
    fig, ax = plt.subplots(figsize=(7.5, 6.5 * (extent[3] - extent[2]) / span + 1.2))
    norm = Normalize(float(h.min()), float(h.max()) + 1e-6)
    cmap = plt.get_cmap("gist_earth")
    relief = LightSource(azdeg=315, altdeg=35).shade(
        h[::-1], cmap=cmap, norm=norm, blend_mode="soft", vert_exag=3.0, dx=res, dy=res
    )
    ax.imshow(relief, extent=extent)
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=ax, label="height [m]", shrink=0.8)
    ax.plot(x, y, "k-", lw=1.2, label="path")
    restricted = record["restricted"]
    if restricted.any():
        seg_x = np.where(restricted, x, np.nan)
        seg_y = np.where(restricted, y, np.nan)
        ax.plot(seg_x, seg_y, "-", color="C3", lw=3.5, label="restricted")
    ax.plot(x[0], y[0], "o", color="k", label="start")
    margin_min = np.fmin.reduce(
        [
            record[f"margin_{k}"]
            for k in ("pitch_backward", "pitch_forward", "roll_right", "roll_left")
        ]
    )
    if (margin_min < 0).any():
        ax.plot(x[-1], y[-1], "X", color="C3", ms=12, label="turnover")
    else:
        ax.plot(x[-1], y[-1], "s", color="k", label="end")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title(f"{record.meta.get('scenario', '')}  ({record.meta.get('supervisor', '')})")
    fig.tight_layout()
    out = _save(fig, Path(path), dpi)
    plt.close(fig)
    return out


def write_plots(record: RunRecord, terrain: Heightmap, out_dir: str | Path) -> list[Path]:
    """Both figures into ``out_dir`` (created if needed)."""
    d = Path(out_dir)
    d.mkdir(parents=True, exist_ok=True)
    return [plot_signals(record, d / "signals.png"), plot_path(record, terrain, d / "path.png")]
