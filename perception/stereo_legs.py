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
from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy import optimize

from perception.frames import box_pixels

MAD_TO_SIGMA = 1.4826
AREA_HALF_PX = 3  # an edge's area window: the crossing +-3 pixels (the blur of the edge must fit in it)
AREA_LEVEL_PX = 3  # the cold level: the median of 3 pixels beyond the window
# A leg's right-image width may differ from what its left-image width and range predict by this much (its edges'
# noise is a few hundredths of a pixel: 0.05 px, NoiseModel.legs_disparity_px and legs_column_px as the TMF
# experiment calibrates them, experiments/tmf/experiment.py); more, and an occluder's edge stands in for one of the
# leg's.
WIDTH_TOLERANCE_PX = 1.0
# Both legs have one radius: two ranged legs whose radii differ by more than this, as pixels of left-image width, have
# one range wrong. A leg ranged by one right edge has no width check, and a pole cutting that edge moves it unseen (a
# 1.7 px misfit, the leg 4 cm short, at 1.4 m); over 24 stances at the static ranges the misfit stays under 0.42 px
# (the TMF experiment's trials 0-23, `target-tracker experiment tmf --trials 24`).
RADIUS_TOLERANCE_PX = 0.5


@dataclass(frozen=True)
class LegsFit:
    axes_xz: np.ndarray  # (2, 2) each leg's axis (x right, z forward) in the left optical frame, metres, left leg first
    radii_m: np.ndarray  # (2,) each leg's radius
    centre_xz: np.ndarray  # (2,) midpoint of the two axes: the person's centre
    row_px: float  # median image row of the rows used (for the centre's height)
    n_rows: int  # rows with exactly two warm runs in the left image
    edge_sd_px: float  # largest per-row spread (1.4826 MAD) of a used edge column: the edges' own noise
    n_right_edges: int  # right-image edges that fixed the ranges (1 to 4)
    # which legs the right image ranged; a leg it did not (occluded there) is placed by the ranged leg's radius and
    # its own left-image angular width (both legs one radius)
    ranged: tuple[bool, bool] = (True, True)
    widths_px: np.ndarray = field(default_factory=lambda: np.zeros(2))  # (2,) each leg's left-image width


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
        phi_r, alpha_r = _right_angles(d, phi, alpha, baseline_m)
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


@dataclass(frozen=True)
class _LeftEdges:
    """The left image's legs: per used row (``rows``, image rows), each leg's rising and falling edge columns."""

    t: float  # the warm threshold (the same in both images)
    rows: np.ndarray  # (n,) indices into ``ys``
    ys: np.ndarray  # the rows below the box's middle
    ll: np.ndarray  # (n, 2) each leg's left edge column
    lr: np.ndarray  # (n, 2) each leg's right edge column


def _left_edges(left: np.ndarray, box, min_rows: int, min_width_px: int) -> _LeftEdges | None:
    """The rows below the box's middle that show exactly two whole warm runs (the legs) in the left image, with the
    runs' sub-pixel edges; None when fewer than ``min_rows`` rows do."""
    w = left.shape[1]
    x0, y0, x1, y1 = box_pixels(box, w, left.shape[0])
    if x1 - x0 < 3 or y1 - y0 < 3:
        return None
    t_otsu, _ = cv2.threshold(left[y0:y1, x0:x1], 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    t = float(t_otsu) + 0.5  # cv2.threshold keeps values > t_otsu: the crossing sits between the two levels
    margin = max(4, int(0.1 * (x1 - x0)))  # a detection box may cut a leg's outer edge
    lo_l, hi_l = max(x0 - margin, 0), min(x1 + margin, w)
    ys = np.arange((y0 + y1) // 2, y1)  # below the box's middle: the legs (the hips at about half the height)
    img_l = left[ys].astype(np.float64)
    # rows with exactly two warm runs, whole (off the window's sides), wide and apart enough for the edges' area
    # windows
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
    return _LeftEdges(t=t, rows=rows, ys=ys, ll=ll, lr=lr)


def _leg_angles(ll: np.ndarray, lr: np.ndarray, fx: float, cx: float) -> tuple[np.ndarray, np.ndarray]:
    """Each leg's bearing ``phi`` and angular half-width ``alpha`` from its edges' medians over the rows."""
    b_l = np.arctan((np.median(ll, axis=0) - cx) / fx)
    b_r = np.arctan((np.median(lr, axis=0) - cx) / fx)
    return 0.5 * (b_l + b_r), 0.5 * (b_r - b_l)


def _midpoint_bearing(phi: np.ndarray, sin_alpha: np.ndarray) -> float:
    """The bearing of two legs' midpoint from their bearings and ``sin(alpha)``: with one radius for both, their
    ranges are in the ratio ``1 / sin(alpha)``."""
    scale = 1.0 / np.clip(sin_alpha, 1e-9, 1.0)
    return float(math.atan2(float(np.sum(scale * np.sin(phi))), float(np.sum(scale * np.cos(phi)))))


def left_centre_bearing(left: np.ndarray, box: tuple[float, float, float, float], fx: float, cx: float,
                        min_rows: int = 8, min_width_px: int = 3) -> float | None:
    """:func:`centre_bearing` from the left image alone, without a stereo fit: where the right camera does not show
    the legs (occluded, cut by the image border) the left image still gives their midpoint's bearing. None when the
    box does not show two legs in ``min_rows`` rows. Inputs as for :func:`fit_legs`."""
    edges = _left_edges(left, box, min_rows, min_width_px)
    if edges is None:
        return None
    ok = np.all(np.isfinite(edges.ll) & np.isfinite(edges.lr), axis=1)
    if ok.sum() < min_rows:
        return None
    phi, alpha = _leg_angles(edges.ll[ok], edges.lr[ok], fx, cx)
    if np.any(alpha <= 0):
        return None
    return _midpoint_bearing(phi, np.sin(alpha))


def _right_angles(d: float, phi: float, alpha: float, baseline_m: float) -> tuple[float, float]:
    """The right camera's bearing and angular half-width of a cylinder at range ``d`` along the left camera's
    ``phi`` that the left camera sees with half-width ``alpha``."""
    vx, vz = d * math.sin(phi) - baseline_m, d * math.cos(phi)
    return math.atan2(vx, vz), math.asin(min(d * math.sin(alpha) / math.hypot(vx, vz), 1.0))


def _mad_sd(v: np.ndarray) -> float:
    return MAD_TO_SIGMA * float(np.median(np.abs(v - np.median(v))))


def fit_legs(left: np.ndarray, right: np.ndarray, box: tuple[float, float, float, float], fx: float, cx: float,
             baseline_m: float, range_hint_m: float, min_rows: int = 8, tolerance: float = 0.25,
             min_width_px: int = 3, width_tolerance_px: float = WIDTH_TOLERANCE_PX,
             one_range: bool = True, radius_tolerance_px: float = RADIUS_TOLERANCE_PX,
             doffs_px: float = 0.0) -> LegsFit | None:
    """The two legs' axes inside ``box`` (left-image pixels) of a rectified, level pair; None when the box does not
    show two legs in enough rows, or the right image does not show their edges near the hinted disparity.

    A leg that the right image shows at a width its left-image width and range rule out (by more than
    ``width_tolerance_px``) is cut there by something in front of the right camera (a pole), and one of its edges is
    the occluder's: its right edges are not used. Two ranged legs whose radii differ by more than
    ``radius_tolerance_px`` (as left-image width) have one range wrong: the leg ranged by one right edge (no width
    vouches for it) loses its range; where both were ranged by one edge, nothing tells which, and the fit is refused.
    With ``one_range``, one leg ranged by the right image is enough:
    the other, hidden from the right camera, is placed along its left-image bearing at the range where it shows the
    ranged leg's radius (``ranged`` says which), where both of the ranged leg's right edges show (its width vouches
    for them); without it, both legs must be ranged.

    ``doffs_px`` is the right camera's principal point's offset, ``cx_right - cx_left``: right-image edges are
    read at their own columns and moved by it into the left camera's principal point, where the geometry is.

    Inputs are checked by the caller (:func:`perception.stereo_thermal.locate_person`): grey uint8 images of one
    size, a finite box, positive ``fx``, ``baseline_m`` and ``range_hint_m``.
    """
    w = left.shape[1]
    left_edges = _left_edges(left, box, min_rows, min_width_px)
    if left_edges is None:
        return None
    t, ys, rows, ll, lr = left_edges.t, left_edges.ys, left_edges.rows, left_edges.ll, left_edges.lr
    x0, _, x1, _ = box_pixels(box, w, left.shape[0])
    d0 = fx * baseline_m / range_hint_m
    margin = max(4, int(0.1 * (x1 - x0)))
    lo_r = max(int(math.floor(x0 - d0 * (1 + tolerance) + doffs_px)) - margin, 0)  # right-image columns
    hi_r = min(int(math.ceil(x1 - d0 * (1 - tolerance) + doffs_px)) + margin, w)
    if hi_r - lo_r < 3:
        return None
    img_r = right[ys].astype(np.float64)
    clear = AREA_HALF_PX + AREA_LEVEL_PX + 1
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
    ra, rb = ra - doffs_px, rb - doffs_px  # into the left camera's principal point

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
    phis, alphas = _leg_angles(ll[ok_rows], lr[ok_rows], fx, cx)
    if np.any(alphas <= 0):
        return None
    ranges: list[float | None] = []
    sds, right_sds, n_edges = [], [], []
    for leg, phi, alpha in zip(edges, phis.tolist(), alphas.tolist(), strict=True):
        sds += [_mad_sd(leg["ll"]), _mad_sd(leg["lr"])]
        right_edges = {s: float(np.median(leg[s])) for s in ("left", "right") if len(leg[s]) >= min_rows}
        d = _leg_range(phi, alpha, right_edges, baseline_m, fx, cx, 0.5 * range_hint_m, 2.0 * range_hint_m) \
            if right_edges else None
        if d is not None and len(right_edges) == 2 and \
                _width_misfit_px(d, phi, alpha, right_edges, baseline_m, fx, cx) > width_tolerance_px:
            d = None  # an occluder's edge stands in for one of the leg's
        right_sds.append([_mad_sd(leg[key]) for key in right_edges] if d is not None else [])
        ranges.append(d)
        n_edges.append(len(right_edges) if d is not None else 0)
    if ranges[0] is not None and ranges[1] is not None and \
            _radius_misfit_px(ranges, alphas, fx) > radius_tolerance_px and min(n_edges) < 2:
        if max(n_edges) < 2:
            return None  # both ranged by one edge: either may be the occluded one
        unvouched = int(np.argmin(n_edges))
        ranges[unvouched], n_edges[unvouched], right_sds[unvouched] = None, 0, []
    sds += [sd for leg_sds in right_sds for sd in leg_sds]
    n_right = sum(n_edges)
    ranged = (ranges[0] is not None, ranges[1] is not None)
    known = [d for d in ranges if d is not None]
    # one leg's range stands for both only where its width vouches for it: both its right edges seen (one edge alone
    # may be an occluder's, and nothing would tell)
    if not known or (len(known) == 1 and (not one_range or max(n_edges) < 2)):
        return None
    if len(known) == 1:  # one radius for both legs: the hidden leg's range from its angular width
        i = 0 if ranged[0] else 1
        radius = known[0] * math.sin(float(alphas[i]))
        ranges[1 - i] = radius / math.sin(float(alphas[1 - i]))
    d_a = np.array(ranges, float)
    axes_a = np.stack([d_a * np.sin(phis), d_a * np.cos(phis)], axis=1)
    return LegsFit(axes_xz=axes_a, radii_m=d_a * np.sin(alphas), centre_xz=axes_a.mean(axis=0),
                   row_px=float(np.median(rows)), n_rows=len(rows), edge_sd_px=float(max(sds)), n_right_edges=n_right,
                   ranged=ranged, widths_px=fx * (np.tan(phis + alphas) - np.tan(phis - alphas)))


def _width_misfit_px(d: float, phi: float, alpha: float, right_edges: dict[str, float], baseline_m: float,
                     fx: float, cx: float) -> float:
    """How far (right-image pixels) the leg's right-image width is from what a cylinder of the left image's
    half-angle ``alpha`` at range ``d`` shows there."""
    phi_r, alpha_r = _right_angles(d, phi, alpha, baseline_m)
    width = right_edges["right"] - right_edges["left"]
    predicted = fx * (math.tan(phi_r + alpha_r) - math.tan(phi_r - alpha_r))
    return abs(width - predicted)


def _radius_misfit_px(ranges: list, alphas: np.ndarray, fx: float) -> float:
    """How far (left-image pixels of width) two ranged legs' radii disagree: a leg's width scales with its radius at
    its range, so the log of the radii's ratio times the mean width (``2 f tan(alpha)``, near enough)."""
    radii = np.asarray(ranges, float) * np.sin(alphas)
    return float(np.mean(2.0 * fx * np.tan(alphas)) * abs(math.log(radii[0] / radii[1])))


def centre_bearing(fit: LegsFit) -> float:
    """The bearing (radians, ``atan2(x, z)`` in the left optical frame) of the legs' midpoint from the left image
    alone: each leg's bearing and angular half-width ``alpha`` are the left image's, and with one radius for both
    legs their ranges are in the ratio ``1 / sin(alpha)``, so the right image (the stereo range) is not needed. A ray
    through it is independent of the stereo range's error, which is what a second sensor's ray must be.
    :func:`left_centre_bearing` gives the same from the image, without a fit."""
    d = np.hypot(fit.axes_xz[:, 0], fit.axes_xz[:, 1])
    phi = np.arctan2(fit.axes_xz[:, 0], fit.axes_xz[:, 1])
    return _midpoint_bearing(phi, fit.radii_m / d)
