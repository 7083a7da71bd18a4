"""The camera-inclinometer time offset from a recorded drive on flat ground (pure maths).

On a flat floor the laser line's height in {B} depends only on how the body is pitched
relative to the floor: with the body pitched nose down by theta (about its origin on the
floor), a floor point at distance x appears at z_b = x sin(theta). So every frame gives the
body's pitch, stamped with the frame's capture time, and the inclinometer gives the same pitch
stamped with its own (later) time. The delay is the lag that best aligns the two: the maximum
of their normalised cross-correlation.

Both signals are high-passed by one and the same operator at the frame times (what a smooth
basis of ``highpass_s`` resolution explains is removed, from the line's pitch and from the
inclinometer's interpolated there), which removes what the two do not share (the floor's slope
in the inclinometer, slow acceleration errors, a calibration bias in the line) and filters
both exactly alike. Frames whose line is not straight across (an object or an edge in view:
the line does not see flat floor) are skipped.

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


def smooth(t: FloatArray, x: FloatArray, sigma_s: float) -> FloatArray:
    """A Gaussian-weighted local mean of x (irregular sampling allowed); symmetric, so it
    shifts nothing in time."""
    out = np.empty_like(x)
    for lo in range(0, t.size, 512):
        g = t[lo : lo + 512, None]
        first = int(np.searchsorted(t, g[0, 0] - 4 * sigma_s))
        last = int(np.searchsorted(t, g[-1, 0] + 4 * sigma_s))
        w = np.exp(-0.5 * ((t[None, first:last] - g) / sigma_s) ** 2)
        out[lo : lo + 512] = (w @ x[first:last]) / w.sum(axis=1)
    return out


class _HighPass:
    """Removes what a smooth basis (Gaussian bumps every half ``window_s``, and a constant)
    explains at given sample times. The SAME operator is applied to the line's pitch and to the
    inclinometer's interpolated at those times, so both are filtered exactly alike."""

    def __init__(self, t: FloatArray, window_s: float) -> None:
        step = window_s / 2
        centres = np.arange(t[0], t[-1] + step, step)
        basis = np.exp(-0.5 * ((t[:, None] - centres[None, :]) / step) ** 2)
        self.basis = np.column_stack([np.ones_like(t), basis])
        self.pinv = np.linalg.pinv(self.basis)

    def __call__(self, x: FloatArray) -> FloatArray:
        out: FloatArray = x - self.basis @ (self.pinv @ x)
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
    tf: FloatArray,
    a: FloatArray,
    hp: _HighPass,
    imu: tuple[FloatArray, FloatArray],
    lags: FloatArray,
) -> FloatArray:
    """Correlation of the high-passed line pitch ``a`` with the inclinometer at tf + lag."""
    ti, xi = imu
    out = np.empty(lags.shape)
    na = math.sqrt(float(a @ a))
    for k, lag in enumerate(lags):
        b = hp(np.interp(tf + lag, ti, xi))
        den = na * math.sqrt(float(b @ b))
        out[k] = float(a @ b) / den if den > 0 else 0.0
    return out


def _peak(
    tf: FloatArray,
    xf: FloatArray,
    ti: FloatArray,
    xi: FloatArray,
    *,
    max_lag_s: float,
    window_s: float,
) -> tuple[float, float, float | None]:
    """(lag, correlation, best other peak) by a coarse search and a fine refinement. ``tf``
    must lie within the inclinometer record for every lag searched."""
    hp = _HighPass(tf, window_s)
    a = hp(xf)
    coarse = np.arange(-max_lag_s, max_lag_s + 1e-9, 0.005)
    c = _correlation(tf, a, hp, (ti, xi), coarse)
    best = int(np.argmax(c))
    interior = (c[1:-1] >= c[:-2]) & (c[1:-1] >= c[2:])
    # another peak counts only if the curve dips between it and the best one (not a ripple)
    second: float | None = None
    for i in np.flatnonzero(interior) + 1:
        lo, hi = sorted((int(i), best))
        if i != best and float(np.min(c[lo : hi + 1])) < c[i] - AMBIGUITY_MARGIN:
            second = float(c[i]) if second is None else max(second, float(c[i]))
    fine = np.arange(coarse[best] - 0.006, coarse[best] + 0.006 + 1e-9, 0.0005)
    fine = fine[np.abs(fine) <= max_lag_s]
    cf = _correlation(tf, a, hp, (ti, xi), fine)
    j = int(np.argmax(cf))
    lag = float(fine[j])
    if 0 < j < len(fine) - 1:
        y0, y1, y2 = cf[j - 1], cf[j], cf[j + 1]
        den = y0 - 2 * y1 + y2
        if den < 0:
            lag += 0.0005 * 0.5 * float(y0 - y2) / float(den)
    return lag, float(cf[j]), second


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
    # frames whose time plus any searched lag stays inside the inclinometer record
    inside = (tf >= ti[0] + max_lag_s) & (tf <= ti[-1] - max_lag_s)
    tf, xf = tf[inside], xf[inside]
    span = float(tf[-1] - tf[0]) if tf.size else 0.0
    if tf.size < 30 or span < 4 * highpass_s:
        raise TimeOffsetError(
            f"the camera and inclinometer records overlap for {max(span, 0):.1f} s; record "
            f"at least {4 * highpass_s + 2 * max_lag_s:.0f} s with both"
        )
    # the inclinometer lightly smoothed (sigma two samples): its noise then interpolates
    # alike wherever between samples a frame time falls
    period = float(np.median(np.diff(ti)))
    xi = smooth(ti, xi, 2 * period)
    excitation = math.degrees(float(np.std(_HighPass(tf, highpass_s)(xf))))
    problems: list[str] = []
    if excitation < MIN_EXCITATION_DEG:
        problems.append(
            f"the body hardly pitched ({excitation:.2f} deg RMS, need {MIN_EXCITATION_DEG}): "
            "rock the robot on its tracks or drive its rear over boards while the laser sees "
            "flat floor"
        )
    lag, corr, second = _peak(tf, xf, ti, xi, max_lag_s=max_lag_s, window_s=highpass_s)
    seg_lags: list[float] = []
    for part in np.array_split(np.arange(tf.size), SEGMENTS):
        seg_t, seg_x = tf[part], xf[part]
        if part.size < 20 or seg_t[-1] - seg_t[0] < 2 * highpass_s:
            continue
        if math.degrees(float(np.std(_HighPass(seg_t, highpass_s)(seg_x)))) < MIN_EXCITATION_DEG:
            continue
        s_lag, s_corr, _ = _peak(seg_t, seg_x, ti, xi, max_lag_s=max_lag_s, window_s=highpass_s)
        if s_corr >= MIN_CORRELATION:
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
