"""A person's centre from the legs' silhouettes in a rectified, level thermal stereo pair.

Why: the paper's stereo position is the median of the matched features (:mod:`perception.stereo_thermal`),
and the features sit wherever the body shows corners: on a turned person often on one leg's edge only, or on
the far corners of the torso's underside, 30-100 mm off the body's centre whatever their number. The legs are
the one part of a standing or walking person that a stereo camera sees whole at every range (at 0.76 m it sees
little else), and the midpoint of their two axes is the body's centre (the legs swing symmetrically about it).

Each leg is taken as a vertical cylinder: in a level camera its silhouette is two image columns, and the
bisector of their two bearings passes through the axis exactly (the two tangent lines of a circle are symmetric
about the line to its centre), whatever the cylinder's radius. The left image gives each leg's bearing ``phi``
and angular half-width ``alpha`` (``sin(alpha) = r / D``); the right image's edges of the same leg fix its range
``D``: for a candidate ``D`` the axis and radius follow, and so the right camera's predicted edge bearings, and
``D`` is the root of the predicted-minus-measured bearings (one right edge is enough: at close range the right
camera loses the left leg's outer edge past the image border). With both right edges this is the bisectors'
triangulation, ``Z = f B / (u_l - u_r)``. The warm runs along each row are those above the warm (Otsu) threshold,
the same threshold in both images (thermal grey is radiometric); each run's edges are then placed by area between
the run's warm level and the background's (:func:`_area_edges`), and the per-leg edges are the medians over the rows
below the box's middle that show exactly two warm runs in the left image. Right-image edges are paired
with the left ones through a first range (the features' depth): the legs can be a baseline apart, so a pairing
must be within ``tolerance`` of the disparity that range predicts. Frames are those of
:mod:`perception.stereo_thermal`: the left camera's optical frame, x right, z forward.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import optimize

from perception.frames import box_pixels

MAD_TO_SIGMA = 1.4826
AREA_HALF_PX = 3  # an edge's area window: the crossing +-3 pixels (the blur of the edge must fit in it)
AREA_LEVEL_PX = 3  # the cold level: the median of 3 pixels beyond the window


@dataclass(frozen=True)
class LegsFit:
    axes_xz: np.ndarray  # (2, 2) each leg's axis (x right, z forward) in the left optical frame, metres, left leg first
    radii_m: np.ndarray  # (2,) each leg's radius
    centre_xz: np.ndarray  # (2,) midpoint of the two axes: the person's centre
    row_px: float  # median image row of the rows used (for the centre's height)
    n_rows: int  # rows with exactly two warm runs in the left image
    edge_sd_px: float  # largest per-row spread (1.4826 MAD) of a used edge column: the edges' own noise
    n_right_edges: int  # right-image edges that fixed the ranges (2 to 4)


def _runs(block: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every warm run (values above ``t``) of every row of ``block``: (row, first warm column, first cold column
    after it), ordered by row then column; a run that meets the block's side has its start 0 or its end the width."""
    above = np.zeros((block.shape[0], block.shape[1] + 2), np.int8)
    above[:, 1:-1] = block > t
    d = np.diff(above, axis=1)
    rows, starts = np.nonzero(d == 1)
    _, ends = np.nonzero(d == -1)  # same order: runs alternate, and every row's runs close (padded with cold)
    return rows, starts, ends


def _area_edges(img: np.ndarray, rows: np.ndarray, first: np.ndarray, t: float, rising: bool) -> np.ndarray:
    """Sub-pixel edge columns by area: with the profile normalised between the cold and the warm level (the medians
    of ``AREA_LEVEL_PX`` pixels either side, beyond a window of the threshold's crossing +-``AREA_HALF_PX``), the warm
    part of the window is as wide as its normalised sum. Exact for an edge blurred by any symmetric spread (pixel
    area, optics), where the threshold's crossing is off by up to a third of a pixel with the sign of the edge's
    sub-pixel phase, a bias that rows do not average out (a vertical edge has one phase). ``first``: the first pixel
    on the far side of the edge (warm for a rising edge). NaN where the windows leave the image."""
    h, w = img.shape
    p0 = img[rows, np.clip(first - 1, 0, w - 1)]
    p1 = img[rows, np.clip(first, 0, w - 1)]
    with np.errstate(divide="ignore", invalid="ignore"):
        cf = np.rint(first - 1 + (t - p0) / (p1 - p0))  # float: a flat pair gives inf or NaN, refused below
    reach = AREA_HALF_PX + AREA_LEVEL_PX
    ok = (first >= 1) & (first < w) & np.isfinite(cf) & (cf - reach >= 0) & (cf + reach < w)
    c = np.where(ok, cf, reach).astype(int)
    win = img[rows[:, None], c[:, None] + np.arange(-AREA_HALF_PX, AREA_HALF_PX + 1)]
    below = np.median(img[rows[:, None], c[:, None] - AREA_HALF_PX - AREA_LEVEL_PX + np.arange(AREA_LEVEL_PX)], axis=1)
    above = np.median(img[rows[:, None], c[:, None] + AREA_HALF_PX + 1 + np.arange(AREA_LEVEL_PX)], axis=1)
    cold, warm = (below, above) if rising else (above, below)
    ok &= warm - cold >= 1.0
    with np.errstate(divide="ignore", invalid="ignore"):
        n = np.clip((win - cold[:, None]) / (warm - cold)[:, None], 0.0, 1.0).sum(axis=1)
    edge = c + AREA_HALF_PX + 0.5 - n if rising else c - AREA_HALF_PX - 0.5 + n
    return np.where(ok, edge, np.nan)


def _bearing(u: float, fx: float, cx: float) -> float:
    return math.atan((u - cx) / fx)


def _leg_range(phi: float, alpha: float, right_edges: dict[str, float], baseline_m: float, fx: float, cx: float,
               lo_m: float, hi_m: float) -> float | None:
    """The range along ``phi`` at which a cylinder of half-angle ``alpha`` shows ``right_edges`` in the right camera."""
    meas = {k: _bearing(u, fx, cx) for k, u in right_edges.items()}

    def residual(d: float) -> float:
        cx_, cz = d * math.sin(phi), d * math.cos(phi)
        vx, vz = cx_ - baseline_m, cz
        dist = math.hypot(vx, vz)
        phi_r, alpha_r = math.atan2(vx, vz), math.asin(min(d * math.sin(alpha) / dist, 1.0))
        s = 0.0
        if "left" in meas:
            s += phi_r - alpha_r - meas["left"]
        if "right" in meas:
            s += phi_r + alpha_r - meas["right"]
        return s

    f_lo, f_hi = residual(lo_m), residual(hi_m)
    if not (math.isfinite(f_lo) and math.isfinite(f_hi)) or f_lo * f_hi > 0:
        return None
    return float(optimize.brentq(residual, lo_m, hi_m, xtol=1e-7))


def fit_legs(left: np.ndarray, right: np.ndarray, box: tuple[float, float, float, float], fx: float, cx: float,
             baseline_m: float, range_hint_m: float, min_rows: int = 8, tolerance: float = 0.25,
             min_width_px: int = 3) -> LegsFit | None:
    """The two legs' axes inside ``box`` (left-image pixels) of a rectified, level pair; None when the box does not
    show two legs in enough rows, or the right image does not show their edges near the hinted disparity.

    Inputs are checked by the caller (:func:`perception.stereo_thermal.locate_person`): grey uint8 images of one
    size, a finite box, positive ``fx``, ``baseline_m`` and ``range_hint_m``.
    """
    w = left.shape[1]
    x0, y0, x1, y1 = box_pixels(box, w, left.shape[0])
    if x1 - x0 < 3 or y1 - y0 < 3:
        return None
    t_otsu, _ = cv2.threshold(left[y0:y1, x0:x1], 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    t = float(t_otsu) + 0.5  # cv2.threshold keeps values > t_otsu: the crossing sits between the two levels
    d0 = fx * baseline_m / range_hint_m
    margin = max(4, int(0.1 * (x1 - x0)))  # a detection box may cut a leg's outer edge
    lo_l, hi_l = max(x0 - margin, 0), min(x1 + margin, w)
    lo_r = max(int(math.floor(x0 - d0 * (1 + tolerance))) - margin, 0)
    hi_r = min(int(math.ceil(x1 - d0 * (1 - tolerance))) + margin, w)
    if hi_r - lo_r < 3:
        return None
    ys = np.arange((y0 + y1) // 2, y1)  # below the box's middle: the legs (the hips at about half the height)
    img_l, img_r = left[ys].astype(np.float64), right[ys].astype(np.float64)
    # left image: rows with exactly two warm runs, whole (off the window's sides), wide and apart enough for the
    # edges' area windows
    r, s0, e0 = _runs(img_l[:, lo_l:hi_l], t)
    two = np.flatnonzero(np.bincount(r, minlength=len(ys)) == 2)
    sel = np.isin(r, two)
    s0, e0 = s0[sel].reshape(-1, 2) + lo_l, e0[sel].reshape(-1, 2) + lo_l
    room = 2 * (AREA_HALF_PX + AREA_LEVEL_PX) + 1  # a run holds both its edges' windows and warm levels
    clear = AREA_HALF_PX + AREA_LEVEL_PX + 1  # cold pixels a run needs beside an edge for its window and cold level
    good = ((s0[:, 0] > lo_l) & (e0[:, 1] < hi_l) & (np.min(e0 - s0, axis=1) >= max(min_width_px, room))
            & (s0[:, 1] - e0[:, 0] >= clear))
    rows, s0, e0 = two[good], s0[good], e0[good]
    if len(rows) < min_rows:
        return None
    ll = _area_edges(img_l, np.repeat(rows, 2), s0.ravel(), t, True).reshape(-1, 2)  # (rows, leg)
    lr = _area_edges(img_l, np.repeat(rows, 2), e0.ravel(), t, False).reshape(-1, 2)
    # right image: every whole run's edges in those rows, paired with a left edge when exactly one lies within
    # the tolerance of the hinted disparity (two candidates: ambiguous, neither is used)
    rr, s1, e1 = _runs(img_r[rows, lo_r:hi_r], t)
    wide = e1 - s1 >= min_width_px
    rr, s1, e1 = rr[wide], s1[wide], e1[wide]
    same_row = rr[1:] == rr[:-1]
    gap = np.where(same_row, s1[1:] - e1[:-1], np.iinfo(np.int64).max)  # cold pixels between a run and the next
    clear_before = np.concatenate([[True], gap >= clear])  # an edge's area window must not reach the next run
    clear_after = np.concatenate([gap >= clear, [True]])
    ra = np.where((s1 > 0) & clear_before, _area_edges(img_r, rows[rr], s1 + lo_r, t, True), np.nan)
    rb = np.where((e1 < hi_r - lo_r) & clear_after, _area_edges(img_r, rows[rr], e1 + lo_r, t, False), np.nan)

    def paired(left_edges: np.ndarray, cands: np.ndarray) -> np.ndarray:
        """(rows, leg) the one right edge near each left edge minus d0, NaN where none or two."""
        k = np.arange(len(rr)) - np.searchsorted(rr, rr)  # rank of each run within its row
        table = np.full((len(rows), max(int(k.max()) + 1 if len(k) else 1, 1)), np.nan)
        table[rr, k] = cands
        near = np.abs(table[:, None, :] - (left_edges - d0)[:, :, None]) <= tolerance * d0  # NaN compares False
        return np.where(near.sum(axis=2) == 1, np.nansum(np.where(near, table[:, None, :], 0.0), axis=2), np.nan)

    pa, pb = paired(ll, ra), paired(lr, rb)
    ok_rows = np.all(np.isfinite(ll) & np.isfinite(lr), axis=1)
    if ok_rows.sum() < min_rows:
        return None
    edges = [{"ll": ll[ok_rows, i], "lr": lr[ok_rows, i], "left": pa[ok_rows, i][np.isfinite(pa[ok_rows, i])],
              "right": pb[ok_rows, i][np.isfinite(pb[ok_rows, i])]} for i in range(2)]
    rows = ys[rows[ok_rows]]
    axes, radii, sds, n_right = [], [], [], 0
    for leg in edges:
        ul, ur = float(np.median(leg["ll"])), float(np.median(leg["lr"]))
        right_edges = {s: float(np.median(leg[s])) for s in ("left", "right") if len(leg[s]) >= min_rows}
        if not right_edges:
            return None
        for key in ("ll", "lr", *right_edges):
            v = np.asarray(leg[key])
            sds.append(MAD_TO_SIGMA * float(np.median(np.abs(v - np.median(v)))))
        b_l, b_r = _bearing(ul, fx, cx), _bearing(ur, fx, cx)
        phi, alpha = 0.5 * (b_l + b_r), 0.5 * (b_r - b_l)
        d = _leg_range(phi, alpha, right_edges, baseline_m, fx, cx, 0.5 * range_hint_m, 2.0 * range_hint_m)
        if d is None:
            return None
        axes.append([d * math.sin(phi), d * math.cos(phi)])
        radii.append(d * math.sin(alpha))
        n_right += len(right_edges)
    axes_a = np.array(axes)
    return LegsFit(axes_xz=axes_a, radii_m=np.array(radii), centre_xz=axes_a.mean(axis=0),
                   row_px=float(np.median(rows)), n_rows=len(rows), edge_sd_px=float(max(sds)), n_right_edges=n_right)


def centre_bearing(fit: LegsFit) -> float:
    """The bearing (radians, ``atan2(x, z)`` in the left optical frame) of the legs' midpoint from the left image
    alone: each leg's bearing and angular half-width ``alpha`` are the left image's, and with one radius for both
    legs their ranges are in the ratio ``1 / sin(alpha)``, so the right image (the stereo range) is not needed. A ray
    through it is independent of the stereo range's error, which is what a second sensor's ray must be."""
    d = np.hypot(fit.axes_xz[:, 0], fit.axes_xz[:, 1])
    phi = np.arctan2(fit.axes_xz[:, 0], fit.axes_xz[:, 1])
    scale = 1.0 / np.clip(fit.radii_m / d, 1e-9, 1.0)  # each leg's range over the common radius
    return float(math.atan2(float(np.sum(scale * np.sin(phi))), float(np.sum(scale * np.cos(phi)))))
