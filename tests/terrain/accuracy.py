"""Prediction error of ``paper`` and ``full`` against ground truth on the harness runs.

Used by the accuracy tests and by bench/terrain_accuracy.py (which prints the figures).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from mas.terrain import FullTerrainModel, PaperTerrainModel, TerrainConfig
from sim.heightmap import Heightmap
from tests.terrain import harness as H
from vehicle.prediction import SampleFlag, TerrainPrediction

FloatArray = H.FloatArray

# name: (terrain, v m/s, omega deg/s, seconds); shared with test_full so ray casts are cached
RUNS: dict[str, tuple[str, float, float, float]] = {
    "straight_ramp": ("ramp", 0.5, 0.0, 8.0),
    "straight_side_slope": ("side_slope", 0.5, 0.0, 6.0),
    "straight_step": ("step", 0.4, 0.0, 7.0),
    "straight_rock_left": ("rock_left", 0.4, 0.0, 6.0),
    "turning_bumps": ("bumps", 0.5, 5.0, 8.0),
    "turning_side_slope": ("side_slope", 0.5, 5.0, 8.0),
    "tight_turn_side_slope": ("side_slope", 0.5, 10.0, 8.0),  # leaves the sensed strip
}


def frames_of(name: str) -> tuple[H.Frame, ...]:
    kind, v, w, seconds = RUNS[name]
    return H.drive(kind, v, w, seconds)


def figures() -> dict[str, dict[str, object]]:
    """Every run's errors in degrees: D_tr for both modes, and full's whole corridor."""
    out: dict[str, dict[str, object]] = {}
    for name, (kind, *_rest) in RUNS.items():
        frames = frames_of(name)
        row: dict[str, object] = {}
        for mode in ("paper", "full"):
            e = errors_at_dtr(mode, kind, frames)
            row[mode] = {"predictions": e.predictions, "cycles": e.cycles, **e.stats()}
        c = errors_corridor(kind, frames)
        row["full_corridor"] = {"poses": c.predictions, **c.stats()}
        out[name] = row
    return out


@dataclass(frozen=True)
class Errors:
    roll_rad: FloatArray  # predicted - true, one per comparable prediction
    pitch_rad: FloatArray
    predictions: int  # cycles with a usable prediction at the compared distance
    cycles: int

    def stats(self) -> dict[str, dict[str, float]]:
        return {"roll": H.stats_deg(self.roll_rad), "pitch": H.stats_deg(self.pitch_rad)}


def run_model(
    mode: str, frames: tuple[H.Frame, ...]
) -> tuple[list[TerrainPrediction], list[FloatArray | None], list[tuple[FloatArray, ...] | None]]:
    """Feed the frames to a model; returns predictions and (for full) each cycle's corridor."""
    p = H.PARAMS
    model: FullTerrainModel | PaperTerrainModel
    model = PaperTerrainModel(p) if mode == "paper" else FullTerrainModel(p, TerrainConfig())
    preds: list[TerrainPrediction] = []
    profiles: list[tuple[FloatArray, ...] | None] = []
    for f in frames:
        preds.append(
            model.update(f.t_s, f.points_b, f.v_mps, f.omega_rad_s, f.roll_rad, f.pitch_rad)
        )
        prof = model.profile if isinstance(model, FullTerrainModel) else None
        if prof is None:
            profiles.append(None)
        else:
            # poses resting on assumed (FILLED) cells are the paper's assumption 2, not a
            # prediction: they are not compared
            filled = (prof.flags & int(SampleFlag.FILLED)) != 0
            roll = np.where(filled, np.nan, prof.roll_rad)
            profiles.append((prof.distance_m, roll, prof.pitch_rad))
    return preds, [None] * len(frames), profiles


def errors_at_dtr(mode: str, kind: str, frames: tuple[H.Frame, ...]) -> Errors:
    """Error of the attitude predicted for D_tr ahead (full: its corridor pose nearest D_tr)."""
    hm = H.make_terrain(kind)
    d_tr = H.PARAMS.d_tr_m
    preds, _, profiles = run_model(mode, frames)
    s_pred, roll_pred, pitch_pred = [], [], []
    for f, pred, prof in zip(frames, preds, profiles, strict=True):
        if mode == "paper":
            if not pred.usable:
                continue
            s = pred.samples[0]
            s_pred.append(f.s_m + s.distance_m)
            roll_pred.append(s.roll_rad)
            pitch_pred.append(s.pitch_rad)
        else:
            assert prof is not None
            dist, roll, pitch = prof
            i = int(np.argmin(np.abs(dist - d_tr)))
            if abs(dist[i] - d_tr) > 0.03 or not math.isfinite(roll[i]):
                continue
            s_pred.append(f.s_m + dist[i])
            roll_pred.append(roll[i])
            pitch_pred.append(pitch[i])
    return _compare(hm, frames, s_pred, roll_pred, pitch_pred, len(frames))


def errors_corridor(kind: str, frames: tuple[H.Frame, ...], behind: bool = False) -> Errors:
    """Error of every known corridor pose of ``full`` (ahead, or behind) against the truth."""
    hm = H.make_terrain(kind)
    _, _, profiles = run_model("full", frames)
    s_pred: list[float] = []
    roll_pred: list[float] = []
    pitch_pred: list[float] = []
    for f, prof in zip(frames, profiles, strict=True):
        assert prof is not None
        dist, roll, pitch = prof
        side = dist < 0 if behind else dist > 0
        keep = side & np.isfinite(roll)
        s_pred += (f.s_m + dist[keep]).tolist()
        roll_pred += roll[keep].tolist()
        pitch_pred += pitch[keep].tolist()
    return _compare(hm, frames, s_pred, roll_pred, pitch_pred, len(frames))


def _compare(
    hm: Heightmap,
    frames: tuple[H.Frame, ...],
    s_pred: list[float],
    roll_pred: list[float],
    pitch_pred: list[float],
    cycles: int,
) -> Errors:
    s = np.array(s_pred)
    tr, tp = H.future_truth(hm, frames, s)
    er = np.array(roll_pred) - tr
    ep = np.array(pitch_pred) - tp
    ok = np.isfinite(er) & np.isfinite(ep)
    return Errors(er[ok], ep[ok], int(ok.sum()), cycles)
