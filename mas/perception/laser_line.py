"""Finding the laser line in a grey camera frame: one sub-pixel row per image column.

Two methods, chosen by ``[laser_line] method``:

``paper``
    The adaptive vertical threshold of eq 3-5, exactly as written: T_v(u) is the maximum of
    column u and the line is every pixel at or above it. :func:`paper_line_mask` returns that
    binary image. For the common per-column API a column's row is the MEAN row of its set pixels
    (so a saturated run gives its middle; a column of equal values gives its middle row). The
    paper never rejects a column: every column has at least one pixel at its own maximum.

``default``
    Per column: the brightest 8-row block (exact, via a packed value/block max), a window of
    that block plus a margin on either side, the local background (the BRIGHTER of the
    window's two end rows, a 2-row subsample next to the line: a laser peak must stand out on
    both sides, which a smooth glare hump or a sky edge does not), and the centroid of the
    intensity above half the peak's contrast. The centroid is unbiased for any symmetric
    profile, so a saturated plateau of laser width gives its centre without a special case. A
    column has NO row when its peak stands less than ``min_contrast`` (or ``min_confidence``
    of the peak) above the background (no line, occlusion, noise, faint glare) or its
    equivalent width exceeds ``max_width_px`` (glare, sky, reflections, wide plateaus).
    A column rejected while its brightest block stands well above its dimmest (a saturated
    glare band or sky above the line) is searched once more, by the block that stands out
    most from the blocks two either side, and accepted on the same criteria at twice the
    contrast: a brighter plateau no longer hides the line below it.

Rows count pixel centres from the top: 12.0 is the centre of the 13th row. Columns without a
line are NaN. Everything is vectorised: no Python loop over columns, and only small windows
around each column's peak are gathered (DESIGN.md §4 has the timing budget).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import IntEnum
from typing import Literal

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float32]
BoolArray = NDArray[np.bool_]
U8Image = NDArray[np.uint8]

_F32_NAN = np.float32(np.nan)
_max_reduce = np.maximum.reduce
BLOCK_ROWS = 8  # rows per block of the coarse peak search; more rows = smaller LUT, wider window


class ColumnStatus(IntEnum):
    LINE = 0  # a laser-like peak: the row is valid
    NO_PEAK = 1  # the brightest pixel is not far enough above the background
    TOO_WIDE = 2  # bright but wider than a laser line: glare, sky, reflection


@dataclass(frozen=True)
class LaserLineConfig:
    """The ``[laser_line]`` section."""

    method: Literal["default", "paper"] = field(
        default="default",
        metadata={"help": "default = sub-pixel peak with rejection; paper = eq 3-5 as written"},
    )
    min_contrast: int = field(
        default=25,
        metadata={
            "ge": 2,
            "le": 254,
            "help": "grey levels the peak must stand above the local background",
        },
    )
    max_width_px: float = field(
        default=8.0,
        metadata={
            "gt": 0.5,
            "le": 64,
            "help": "widest laser-like peak (equivalent width at half contrast)",
        },
    )
    min_confidence: float = field(
        default=0.2,
        metadata={
            "ge": 0,
            "lt": 1,
            "help": "least (peak - background) / peak: rejects faint humps on glare and sky",
        },
    )
    saturation_level: int = field(
        default=250,
        metadata={"ge": 1, "le": 255, "help": "grey level at or above which a peak is saturated"},
    )


@dataclass(frozen=True)
class LineDetails:
    """Per-column diagnostics of a detection (computed on first use)."""

    confidence: FloatArray  # (peak - background) / peak in [0, 1]; 0 where there is no line
    width: FloatArray  # equivalent width (px) at half contrast: a rectangle's width, 0.62 FWHM
    peak: NDArray[np.uint8]  # brightest grey level of each column's window
    background: NDArray[np.uint8]  # local background grey level
    saturated: BoolArray  # peak >= saturation_level
    status: NDArray[np.uint8]  # ColumnStatus per column


class LaserLine:
    """A detection: ``rows[c]`` is the sub-pixel row of the line in column c, NaN for none.

    ``rows`` is float32; treat it as read-only. The per-column diagnostics (``details``,
    ``confidence``, ``width``, ``saturated``, ``status``) are computed on first access.
    """

    __slots__ = ("_cached", "_make", "method", "rows")

    def __init__(self, rows: FloatArray, method: str, details: Callable[[], LineDetails]) -> None:
        self.rows = rows
        self.method = method
        self._make = details
        self._cached: LineDetails | None = None

    def __repr__(self) -> str:
        return f"LaserLine(method={self.method!r}, columns={self.columns}, valid={int(self.valid.sum())})"

    @property
    def columns(self) -> int:
        return int(self.rows.shape[0])

    @property
    def details(self) -> LineDetails:
        if self._cached is None:
            self._cached = self._make()
        return self._cached

    @property
    def valid(self) -> BoolArray:
        return ~np.isnan(self.rows)

    @property
    def confidence(self) -> FloatArray:
        return self.details.confidence

    @property
    def width(self) -> FloatArray:
        return self.details.width

    @property
    def saturated(self) -> BoolArray:
        return self.details.saturated

    @property
    def status(self) -> NDArray[np.uint8]:
        return self.details.status

    def detection_rate(self) -> float:
        return float(np.mean(self.valid)) if self.rows.size else 0.0


def paper_line_mask(image: U8Image) -> BoolArray:
    """Eq 3-5: F_VT(u, u2) = 1 where F(u, u2) >= T_v(u) = max over u2 of F(u, u2)."""
    img = _check_image(image)
    mask: BoolArray = img >= img.max(axis=0)
    return mask


class LaserLineExtractor:
    """Extracts the line from frames of any size; reuses buffers per frame shape.

    Not thread-safe: use one extractor per thread (the MAS has a single perception loop).
    """

    def __init__(self, config: LaserLineConfig | None = None) -> None:
        self.config = config or LaserLineConfig()
        self._plans: dict[tuple[int, ...], _PeakPlan] = {}
        self._last: _PeakPlan | None = None

    def __call__(self, image: U8Image) -> LaserLine:
        plan = self._last
        if (
            plan is not None
            and type(image) is np.ndarray
            and image.shape == plan.shape
            and image.dtype == np.uint8
            and image.flags.c_contiguous
        ):
            return plan.extract(image)  # the steady state: same camera, same frame size
        img = _check_image(image)
        if self.config.method == "paper":
            return _paper_line(img, self.config)
        plan = self._plans.get(img.shape)
        if plan is None:
            plan = _PeakPlan(int(img.shape[0]), int(img.shape[1]), self.config)
            self._plans[plan.shape] = plan
        self._last = plan
        return plan.extract(img)


def extract_laser_line(image: U8Image, config: LaserLineConfig | None = None) -> LaserLine:
    """One-off extraction (builds the lookup tables each call; keep an extractor for a stream)."""
    return LaserLineExtractor(config)(image)


def _check_image(image: U8Image) -> U8Image:
    if (
        type(image) is np.ndarray
        and image.dtype == np.uint8
        and image.ndim == 2
        and image.flags.c_contiguous
        and image.shape[0] >= 3
    ):
        return image
    arr = np.asarray(image)
    if arr.ndim != 2:
        raise ValueError(
            f"laser line: expected a 2-D grey image, got shape {arr.shape}; "
            "convert colour frames with mas.camera.frames.to_grey"
        )
    if arr.dtype != np.uint8:
        raise ValueError(f"laser line: expected 8-bit pixels (uint8), got {arr.dtype}")
    if arr.shape[0] < 3 or arr.shape[1] < 1:
        raise ValueError(f"laser line: image of {arr.shape[1]}x{arr.shape[0]} px is too small")
    return np.ascontiguousarray(arr)


def _paper_line(img: U8Image, cfg: LaserLineConfig) -> LaserLine:
    t_v = img.max(axis=0)
    mask = img >= t_v
    count = mask.sum(axis=0)
    ramp = np.arange(img.shape[0], dtype=np.float64)
    rows = ((ramp @ mask) / count).astype(np.float32)

    def details() -> LineDetails:
        w = rows.shape[0]
        return LineDetails(
            confidence=np.ones(w, np.float32),
            width=count.astype(np.float32),
            peak=t_v,
            background=np.zeros(w, np.uint8),
            saturated=t_v >= cfg.saturation_level,
            status=np.zeros(w, np.uint8),
        )

    return LaserLine(rows, "paper", details)


class _PeakPlan:
    """Lookup tables and buffers for one frame shape (default method).

    Stage 1 finds each column's brightest block exactly: block maxima are written into the
    high bytes of uint16 words whose low bytes hold the block index, so one max-reduce yields
    value and block together (numpy's argmax over axis 0 costs ~14x a max). Equal maxima
    resolve to the LAST block, so a saturated plateau can only extend upwards out of it: the
    window reaches ``above`` rows up (the widest plateau plus background) and ``below`` rows
    down. Stage 2 gathers that (G, W) window. Per-column quantities come from tables indexed
    by the packed words, replacing a dozen small array operations by one lookup each.
    """

    def __init__(self, height: int, width: int, cfg: LaserLineConfig) -> None:
        self.cfg = cfg
        block = min(BLOCK_ROWS, height)
        while -(-height // block) > 256:  # the block index must fit the low byte
            block *= 2
        below = 3
        above = max(5, math.ceil(0.5 * cfg.max_width_px) + 1)
        g = min(block + above + below, height)
        self.h, self.w, self.block, self.g = height, width, block, g
        self.shape = (height, width)
        self.full_blocks = height // block
        self.tail = height % block != 0
        nb = self.full_blocks + int(self.tail)
        block_top = np.minimum(np.arange(nb) * block, height - block)
        win_top = np.clip(block_top - above, 0, height - g)

        little = sys.byteorder == "little"
        self.packed = np.empty((nb, width), np.uint16)
        self.packed_bytes = self.packed.view(np.uint8).reshape(nb, width, 2)
        self.packed_bytes[:, :, 0 if little else 1] = np.arange(nb, dtype=np.uint8)[:, None]
        self.packed_high = self.packed_bytes[:, :, 1 if little else 0]  # the value byte
        self.low_byte = 0 if little else 1  # of each packed word
        blk = np.minimum(np.arange(256), nb - 1)
        self.lut_offset = (win_top[blk] * width).astype(np.intp)  # block -> flat offset
        self.lut_top = win_top[blk].astype(np.float32)  # block -> window top row
        # key = peak << 8 | background
        words = np.arange(65536)
        peak, bg = words >> 8, words & 0xFF
        half = (peak + bg) // 2
        self.lut_half = half.astype(np.uint8)
        # reject when area above half > max_width * (peak - half), or the peak is too weak
        strong = (peak - bg >= cfg.min_contrast) & (peak - bg >= cfg.min_confidence * peak)
        self.lut_area_max = np.where(strong, cfg.max_width_px * (peak - half), -1.0).astype(
            np.float32
        )
        self.base = np.arange(g)[:, None] * width + np.arange(width)
        self.index = np.empty((g, width), np.intp)
        self.window = np.empty((g, width), np.uint8)
        self.window_first, self.window_last = self.window[0], self.window[g - 1]
        self.background = np.empty(width, np.uint8)
        self.above = np.empty((g, width), np.uint8)
        # one extra constant row keeps the area positive without another array operation
        self.above_f = np.zeros((g + 1, width), np.float32)
        self.above_f[g] = 1e-6
        self.above_rows = self.above_f[:g]
        self.moments = np.zeros((2, g + 1), np.float32)
        self.moments[0] = 1.0
        self.moments[1, :g] = np.arange(g)
        self.word = np.empty(width, np.uint16)  # reused: only fresh arrays leave extract()
        self.word_low = self.word.view(np.uint8)[self.low_byte :: 2]  # the block indices
        self.blocks_shape = (self.full_blocks, block, width)
        self.hot = (
            self.packed, self.word, self.word_low, self.base, self.lut_offset, self.index,
            self.window, self.window_first, self.window_last, self.background, self.lut_half,
            self.above, self.above_rows, self.moments, self.above_f, self.lut_top,
            self.lut_area_max, cfg,
        )  # fmt: skip

    def extract(self, img: U8Image) -> LaserLine:
        # Every numpy call costs ~1 us of dispatch here, as much as the arithmetic on 320
        # columns, so the steps below need as few calls (and attribute lookups) as possible.
        if self.tail:
            self._block_maxima_with_tail(img)
        else:
            self.packed_high[...] = _max_reduce(img.reshape(self.blocks_shape), 1)
        (
            packed,
            word,
            blk,
            base,
            lut_offset,
            index,
            window,
            first,
            last,
            background,
            lut_half,
            above,
            above_rows,
            moments,
            above_f,
            lut_top,
            lut_area_max,
            cfg,
        ) = self.hot
        # stage 1: peak << 8 | block, the brightest block of each column
        _max_reduce(packed, 0, out=word)
        # stage 2: the window around it, thresholded at half contrast
        np.add(base, lut_offset.take(blk), index)
        win = img.ravel().take(index, None, window, "clip")
        key: NDArray[np.uint16] = word - blk  # peak << 8 ...
        key += np.maximum(first, last, out=background)  # ... | background
        half = lut_half.take(key)
        np.subtract(np.maximum(win, half, out=above), half, above_rows)
        m = moments @ above_f  # (2, W): area and first moment above half contrast
        area = m[0]
        rows = m[1]
        rows /= area
        rows += lut_top.take(blk)
        rows[area > lut_area_max.take(key)] = _F32_NAN
        # A rejected column whose brightest block stands well above its dimmest (a glare band,
        # the sky) may still hold the line elsewhere.
        missing = np.isnan(rows)
        if missing.any():
            missing &= (key >> 8) >= (packed.min(axis=0) >> 8) + 2 * cfg.min_contrast
            cols = np.flatnonzero(missing)
            if cols.size:
                self._second_pass(img, cols, rows, key, area)
        return LaserLine(rows, "default", lambda: _details(key, area, cfg))

    def _second_pass(
        self,
        img: U8Image,
        cols: NDArray[np.intp],
        rows: FloatArray,
        key: NDArray[np.uint16],
        area: FloatArray,
    ) -> None:
        """Columns whose brightest block was rejected as too wide (a glare band or the sky
        above the line): search again by the block standing out most from the blocks two
        either side (a plateau stands out by nothing, the laser by its contrast) and accept
        it on the same half-contrast criteria. Only such columns pay for it."""
        blocks = self.packed_high[:, cols].astype(np.int16)  # (nb, n) block maxima
        nb = blocks.shape[0]
        if nb < 3:
            return
        side = np.full_like(blocks, 255)  # the brighter block two either side; edges bright
        side[2:] = blocks[:-2]
        np.maximum(side[:-2], blocks[2:], out=side[:-2])
        blk = (blocks - side).argmax(axis=0)
        g, w, cfg = self.g, self.w, self.cfg
        top = self.lut_offset[blk] // w
        idx = (top[None, :] + np.arange(g)[:, None]) * w + cols[None, :]
        win = img.ravel().take(idx).astype(np.int32)  # (g, n)
        peak = win.max(axis=0)
        bg = np.maximum(win[0], win[g - 1])
        half = (peak + bg) // 2
        above = np.maximum(win - half, 0).astype(np.float32)
        a = above.sum(axis=0) + np.float32(1e-6)
        r = (np.arange(g, dtype=np.float32) @ above) / a + top.astype(np.float32)
        ok = (
            (peak - bg >= 2 * cfg.min_contrast)  # stricter: this column's brightest was not it
            & (peak - bg >= cfg.min_confidence * peak)
            & (a <= cfg.max_width_px * (peak - half))
        )
        if ok.any():
            c = cols[ok]
            rows[c] = r[ok]
            key[c] = (peak[ok] << 8 | bg[ok]).astype(np.uint16)
            area[c] = a[ok]

    def _block_maxima_with_tail(self, img: U8Image) -> None:
        nb_full = self.full_blocks
        self.packed_high[:nb_full] = _max_reduce(
            img[: nb_full * self.block].reshape(self.blocks_shape), 1
        )
        self.packed_high[nb_full] = _max_reduce(img[self.h - self.block :], 0)


def _details(key: NDArray[np.uint16], area: FloatArray, cfg: LaserLineConfig) -> LineDetails:
    peak = (key >> 8).astype(np.uint8)
    bg = (key & 0xFF).astype(np.uint8)
    contrast = peak.astype(np.float32) - bg
    half_height = peak.astype(np.float32) - ((peak.astype(np.int32) + bg) // 2)
    width = np.where(half_height > 0, area / np.maximum(half_height, 1), 0).astype(np.float32)
    status = np.full(peak.shape, ColumnStatus.LINE, np.uint8)
    status[width > cfg.max_width_px] = ColumnStatus.TOO_WIDE
    weak = (contrast < cfg.min_contrast) | (contrast < cfg.min_confidence * peak)
    status[weak] = ColumnStatus.NO_PEAK
    confidence = np.where(peak > 0, contrast / np.maximum(peak, 1), 0).astype(np.float32)
    confidence[status != ColumnStatus.LINE] = 0.0
    return LineDetails(
        confidence=confidence,
        width=width,
        peak=peak,
        background=bg,
        saturated=peak >= cfg.saturation_level,
        status=status,
    )
