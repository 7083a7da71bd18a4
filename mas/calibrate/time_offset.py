"""The camera-inclinometer time offset from a recorded drive on flat ground (pure maths).

On a flat floor the laser line's height in {B} depends only on how the body is pitched
relative to the floor: with the body pitched nose down by theta (about its origin on the
floor), a floor point at distance x appears at z_b = x sin(theta). So every frame gives the
body's pitch, stamped with the frame's capture time, and the inclinometer gives the same pitch
stamped with its own (later) time. The delay is the lag that best aligns the two: the maximum
of their normalised cross-correlation.

Both signals are high-passed first (a centred moving mean over ``highpass_s`` is subtracted),
which removes what the two do not share: the floor's slope in the inclinometer, slow
acceleration errors, a calibration bias in the line. Frames whose line is not straight across
(an object or an edge in view: the line does not see flat floor) are skipped.

The result carries a confidence: the peak correlation, the estimates from four separate parts
of the recording (their spread gives the uncertainty), and the next-best peak (a periodic
motion aligns at several lags).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehicle.frames import FloatArray

# what the MAS records (common.recorder): the line per frame, the inclinometer per reading
LINE_CHANNEL = "mas/line"  # {t_s: frame capture time, rows: [row or null per column]}
IMU_CHANNEL = "mas/imu"  # {t_s: reading time, roll_rad, pitch_rad} in {B}

MIN_LINE_POINTS = 20
MAX_LINE_ROUGHNESS_M = 0.006  # RMS of a frame's points about a straight line across
MIN_EXCITATION_DEG = 0.1  # RMS pitch motion (after the high-pass) needed to see anything
MIN_CORRELATION = 0.7
MAX_UNCERTAINTY_S = 0.01
AMBIGUITY_MARGIN = 0.1  # a second peak this close to the best makes the estimate ambiguous
SEGMENTS = 4


class TimeOffsetError(ValueError):
    """The recording cannot give an estimate; the message says what to record instead."""


def line_pitch(points_b: FloatArray) -> float:
    """The body's pitch relative to a flat floor implied by one frame's laser points in {B}
    (NaN when the line is too short or not straight, i.e. not on flat floor)."""
    pts = np.asarray(points_b, dtype=np.float64).reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if pts.shape[0] < MIN_LINE_POINTS:
        return math.nan
    y, z = pts[:, 1], pts[:, 2]
    design = np.column_stack([np.ones_like(y), y])
    coef, *_ = np.linalg.lstsq(design, z, rcond=None)
    rough = float(np.sqrt(np.mean((z - design @ coef) ** 2)))
    if rough > MAX_LINE_ROUGHNESS_M:
        return math.nan
    return float(np.median(np.arctan2(pts[:, 2], pts[:, 0])))


def highpass(t: FloatArray, x: FloatArray, window_s: float) -> FloatArray:
    """x minus its centred moving mean over ``window_s`` (irregular sampling allowed)."""
    csum = np.concatenate([[0.0], np.cumsum(x)])
    lo = np.searchsorted(t, t - window_s / 2, side="left")
    hi = np.searchsorted(t, t + window_s / 2, side="right")
    mean = (csum[hi] - csum[lo]) / np.maximum(hi - lo, 1)
    out: FloatArray = x - mean
    return out


@dataclass(frozen=True)
class DelayEstimate:
    delay_s: float  # inclinometer stamp minus camera stamp of the same instant
    correlation: float  # peak normalised cross-correlation, 0..1
    uncertainty_s: float  # from the spread of the per-segment estimates
    segment_delays_s: tuple[float, ...]
    second_peak: float | None  # correlation of the next-best alignment, if any
    frames_used: int
    frames_skipped: int
    imu_samples: int
    excitation_deg: float  # RMS pitch motion seen by the line (after the high-pass)
    problems: tuple[str, ...]  # why the estimate is not trustworthy (empty: confident)

    @property
    def confident(self) -> bool:
        return not self.problems


def _correlation(
    tf: FloatArray, xf: FloatArray, ti: FloatArray, xi: FloatArray, lags: FloatArray
) -> FloatArray:
    # normalised by the inclinometer's overall spread, not that of the interpolated values: the
    # noise of interpolated samples depends on where between samples they fall, and a
    # per-lag norm would favour lags that land mid-sample
    out = np.full(lags.shape, np.nan)
    spread_i = float(np.std(xi))
    for k, lag in enumerate(lags):
        at = tf + lag
        ok = (at >= ti[0]) & (at <= ti[-1])
        if ok.sum() < 10:
            continue
        a = xf[ok] - xf[ok].mean()
        b = np.interp(at[ok], ti, xi)
        b = b - b.mean()
        den = math.sqrt(float(a @ a) / a.size) * spread_i * a.size
        out[k] = float(a @ b) / den if den > 0 else np.nan
    return out


def _peak(
    tf: FloatArray, xf: FloatArray, ti: FloatArray, xi: FloatArray, max_lag_s: float
) -> tuple[float, float, float | None]:
    """(lag, correlation, second-best local maximum) by a coarse search and a fine refinement."""
    coarse = np.arange(-max_lag_s, max_lag_s + 1e-9, 0.005)
    c = _correlation(tf, xf, ti, xi, coarse)
    if not np.any(np.isfinite(c)):
        return math.nan, math.nan, None
    c0 = np.where(np.isfinite(c), c, -np.inf)
    best = int(np.argmax(c0))
    interior = (c0[1:-1] >= c0[:-2]) & (c0[1:-1] >= c0[2:])
    maxima = [i + 1 for i in np.flatnonzero(interior) if abs(i + 1 - best) > 2]
    second = max((float(c0[i]) for i in maxima), default=None)
    fine = np.arange(coarse[best] - 0.006, coarse[best] + 0.006 + 1e-9, 0.0005)
    cf = _correlation(tf, xf, ti, xi, fine)
    cf0 = np.where(np.isfinite(cf), cf, -np.inf)
    j = int(np.argmax(cf0))
    lag = float(fine[j])
    if 0 < j < len(fine) - 1 and np.all(np.isfinite(cf[j - 1 : j + 2])):
        y0, y1, y2 = cf[j - 1], cf[j], cf[j + 1]
        den = y0 - 2 * y1 + y2
        if den < 0:
            lag += 0.0005 * 0.5 * float(y0 - y2) / float(den)
    return lag, float(cf0[j]), second


def estimate_delay(
    frame_t_s: FloatArray,
    frame_pitch_rad: FloatArray,
    imu_t_s: FloatArray,
    imu_pitch_rad: FloatArray,
    *,
    max_lag_s: float = 0.5,
    highpass_s: float = 2.0,
) -> DelayEstimate:
    """The delay d with imu_pitch(t + d) ~ frame_pitch(t): the inclinometer's time stamps are
    ``d`` later than the camera's for the same instant."""
    tf = np.asarray(frame_t_s, dtype=np.float64)
    xf = np.asarray(frame_pitch_rad, dtype=np.float64)
    ti = np.asarray(imu_t_s, dtype=np.float64)
    xi = np.asarray(imu_pitch_rad, dtype=np.float64)
    keep = np.isfinite(tf) & np.isfinite(xf)
    skipped = int(tf.size - keep.sum())
    tf, xf = tf[keep], xf[keep]
    ok = np.isfinite(ti) & np.isfinite(xi)
    ti, xi = ti[ok], xi[ok]
    of, oi = np.argsort(tf), np.argsort(ti)
    tf, xf, ti, xi = tf[of], xf[of], ti[oi], xi[oi]
    if tf.size < 30:
        raise TimeOffsetError(
            f"only {tf.size} frames show a straight laser line on flat floor (need 30); "
            "record at least 20 s on a flat, clear floor"
        )
    if ti.size < 30:
        raise TimeOffsetError(f"only {ti.size} inclinometer samples in the recording (need 30)")
    overlap = min(tf[-1], ti[-1]) - max(tf[0], ti[0])
    if overlap < 4 * highpass_s:
        raise TimeOffsetError(
            f"the camera and inclinometer records overlap for {max(overlap, 0):.1f} s; record "
            f"at least {4 * highpass_s:.0f} s"
        )
    xf = highpass(tf, xf, highpass_s)
    xi = highpass(ti, xi, highpass_s)
    # the moving mean is one-sided within half a window of either end: drop those samples
    inner = (tf >= tf[0] + highpass_s / 2) & (tf <= tf[-1] - highpass_s / 2)
    tf, xf = tf[inner], xf[inner]
    inner = (ti >= ti[0] + highpass_s / 2) & (ti <= ti[-1] - highpass_s / 2)
    ti, xi = ti[inner], xi[inner]
    excitation = math.degrees(float(np.sqrt(np.mean(xf**2))))
    problems: list[str] = []
    if excitation < MIN_EXCITATION_DEG:
        problems.append(
            f"the body hardly pitched ({excitation:.2f} deg RMS, need {MIN_EXCITATION_DEG}): "
            "rock the robot on its tracks or drive its rear over boards while the laser sees "
            "flat floor"
        )
    lag, corr, second = _peak(tf, xf, ti, xi, max_lag_s)
    if not math.isfinite(lag):
        raise TimeOffsetError("the camera and inclinometer records do not overlap in time")
    seg_lags: list[float] = []
    for part in np.array_split(np.arange(tf.size), SEGMENTS):
        if part.size < 10:
            continue
        seg_t, seg_x = tf[part], xf[part]
        if math.degrees(float(np.sqrt(np.mean(seg_x**2)))) < MIN_EXCITATION_DEG:
            continue
        s_lag, s_corr, _ = _peak(seg_t, seg_x, ti, xi, max_lag_s)
        if math.isfinite(s_lag) and s_corr >= MIN_CORRELATION:
            seg_lags.append(s_lag)
    if len(seg_lags) >= 2:
        uncertainty = float(np.std(seg_lags, ddof=1) / math.sqrt(len(seg_lags)))
    else:
        uncertainty = math.inf
        problems.append("fewer than two parts of the recording agree: record a longer drive")
    if corr < MIN_CORRELATION:
        problems.append(
            f"the line and inclinometer pitch correlate only {corr:.2f} (need "
            f"{MIN_CORRELATION}): check that the floor is flat and the laser line is detected"
        )
    if uncertainty > MAX_UNCERTAINTY_S and len(seg_lags) >= 2:
        problems.append(
            f"the parts of the recording disagree by {uncertainty * 1e3:.1f} ms (need "
            f"{MAX_UNCERTAINTY_S * 1e3:.0f}): record a longer or livelier drive"
        )
    if second is not None and second > corr - AMBIGUITY_MARGIN:
        problems.append(
            f"another lag aligns almost as well (correlation {second:.2f}): the motion was "
            "too regular; rock the robot irregularly"
        )
    if abs(lag) > max_lag_s - 0.01:
        problems.append(f"the best lag is at the search limit ({max_lag_s} s): raise --max-lag-s")
    return DelayEstimate(
        delay_s=lag,
        correlation=corr,
        uncertainty_s=uncertainty,
        segment_delays_s=tuple(seg_lags),
        second_peak=second,
        frames_used=int(tf.size),
        frames_skipped=skipped,
        imu_samples=int(ti.size),
        excitation_deg=excitation,
        problems=tuple(problems),
    )
