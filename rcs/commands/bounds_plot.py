"""``rcs bounds --plot OUT.png``: the control-region maps over roll x pitch (the paper's Fig. 14
and Fig. 17) for one vehicle, from the shared stability model (vehicle.bounds_at).

Left: Table 2 pitch cases (potential CW split into "hold" and "must decelerate", absolute into CW
and CCW, as the paper's five cases plus our first-match row). Right: Table 3 roll regions at the
given speed (eq 29; with Table 5, s = v_max for any v >= 0). Hatched: statically unstable
terrain (standing still tips it), which ``full`` mode treats as no-go. matplotlib is imported
here only, with the Agg backend, so the rest of ``rcs`` never loads it.
"""

from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any

import numpy as np

from common.files import atomic_write_bytes
from vehicle import PitchAction, PitchCase, VehicleParams, bounds_at

PITCH_CLASSES = [
    ("none", "no pitchover (free)", "#d9f0d3"),
    ("cw_hold", "potential CW: hold v (a_ub < a_c)", "#fee08b"),
    ("cw_stop", "potential CW: must decelerate (a_ub < 0)", "#fdae61"),
    ("ccw", "potential CCW: stop before (a_lb > -a_c)", "#abd9e9"),
    ("abs_cw", "absolute CW (a_ub < -a_c)", "#d73027"),
    ("abs_ccw", "absolute CCW (a_lb > a_c)", "#4575b4"),
]
ROLL_CLASSES = [
    ("A", "A: free", "#d9f0d3"),
    ("B1", "B1: omega <= omega_ub", "#fee08b"),
    ("B2", "B2: omega >= omega_lb", "#c7e9c0"),
    ("C1", "C1: stop (omega_ub < -omega_max)", "#d73027"),
    ("C2", "C2: stop (omega_lb > omega_max)", "#4575b4"),
]


def classify_grid(
    p: VehicleParams, v_mps: float, span_deg: float, step_deg: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(rolls, pitches, pitch class index, roll class index, static no-go) on a grid, in degrees."""
    n = round(2 * span_deg / step_deg) + 1
    axis = np.linspace(-span_deg, span_deg, n)
    pitch_idx = np.zeros((n, n), dtype=int)  # [pitch row, roll column]
    roll_idx = np.zeros((n, n), dtype=int)
    nogo = np.zeros((n, n), dtype=bool)
    roll_names = [c[0] for c in ROLL_CLASSES]
    for i, pitch in enumerate(axis):
        for j, roll in enumerate(axis):
            b = bounds_at(p, math.radians(roll), math.radians(pitch), v_mps)
            pitch_idx[i, j] = _pitch_class(b.pitch_case, b.pitch_action, b.a_ub, p.a_c_mps2)
            roll_idx[i, j] = roll_names.index(b.roll_region.value)
            nogo[i, j] = b.static_nogo
    return axis, axis, pitch_idx, roll_idx, nogo


def _pitch_class(case: PitchCase, action: PitchAction, a_ub: float, a_c: float) -> int:
    if case is PitchCase.ABSOLUTE:
        return 4 if a_ub < -a_c else 5
    if case is PitchCase.POTENTIAL_CW:
        return 1 if action is PitchAction.HOLD else 2
    if case is PitchCase.POTENTIAL_CCW:
        return 3
    return 0


def plot_region_maps(
    p: VehicleParams,
    out: Path,
    *,
    v_mps: float = 0.0,
    span_deg: float = 45.0,
    step_deg: float = 0.5,
    mark: tuple[float, float] | None = None,
) -> dict[str, Any]:
    """Draw both maps into ``out`` (PNG). Returns what was drawn, for tests and the caller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch

    rolls, pitches, pitch_idx, roll_idx, nogo = classify_grid(p, v_mps, span_deg, step_deg)
    plt.rcParams["hatch.color"] = "0.3"
    plt.rcParams["hatch.linewidth"] = 0.5
    fig, axes = plt.subplots(1, 2, figsize=(13.0, 8.2), layout="constrained")
    extent = (rolls[0], rolls[-1], pitches[0], pitches[-1])
    drawn: dict[str, Any] = {"pitch": {}, "roll": {}}
    for ax, idx, classes, title, key in (
        (axes[0], pitch_idx, PITCH_CLASSES, "Table 2: pitchover cases (cf. Fig. 14)", "pitch"),
        (axes[1], roll_idx, ROLL_CLASSES, "Table 3: rollover regions (cf. Fig. 17)", "roll"),
    ):
        cmap = ListedColormap([c[2] for c in classes])
        ax.imshow(
            idx,
            origin="lower",
            extent=extent,
            cmap=cmap,
            vmin=-0.5,
            vmax=len(classes) - 0.5,
            interpolation="nearest",
            aspect="equal",
        )
        ax.contour(
            rolls, pitches, idx, levels=np.arange(len(classes)) + 0.5, colors="k", linewidths=0.6
        )
        ax.contourf(
            rolls, pitches, nogo.astype(float), levels=[0.5, 1.5], colors="none", hatches=["//"]
        )
        for k, (name, _label, _colour) in enumerate(classes):
            mask = idx == k
            if not mask.any():
                continue
            rr, pp = np.meshgrid(rolls, pitches)
            cx, cy = float(rr[mask].mean()), float(pp[mask].mean())
            # put the label on a pixel of the region nearest its centroid (regions are not convex)
            d = (rr - cx) ** 2 + (pp - cy) ** 2
            d[~mask] = np.inf
            iy, ix = np.unravel_index(int(np.argmin(d)), d.shape)
            ax.text(
                rolls[ix],
                pitches[iy],
                name.replace("_", " "),
                ha="center",
                va="center",
                fontsize=10,
                fontweight="bold",
                bbox={"boxstyle": "round,pad=0.2", "fc": "white", "alpha": 0.7, "lw": 0},
            )
            drawn[key][name] = int(mask.sum())
        handles = [Patch(facecolor=c, edgecolor="k", label=lab) for _n, lab, c in classes]
        handles.append(
            Patch(
                facecolor="white",
                edgecolor="k",
                hatch="//",
                label="statically unstable (no-go in full)",
            )
        )
        ax.legend(
            handles=handles,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.1),
            ncol=2,
            fontsize=8,
            frameon=False,
        )
        ax.set_title(title)
        ax.set_xlabel("roll [deg]  (+ = left side up)")
        ax.set_ylabel("pitch [deg]  (+ = nose down)")
        ax.axhline(0, color="grey", lw=0.4)
        ax.axvline(0, color="grey", lw=0.4)
        if mark is not None:
            ax.plot(*mark, marker="x", color="k", markersize=10, mew=2)
    fig.suptitle(
        f"Control regions for h = {p.cg_height_m:.2f} m   (L_fr = {p.track_length_m:.2f} m, "
        f"W_b = {p.track_width_m:.2f} m, a_c = {p.a_c_mps2:g} m/s^2, "
        f"omega_max = {p.omega_max_dps:g} deg/s, v = {v_mps:g} m/s)",
        fontsize=12,
    )
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    atomic_write_bytes(out, buf.getvalue())
    drawn["nogo_cells"] = int(nogo.sum())
    return drawn
