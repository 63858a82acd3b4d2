"""A person's bearing in a ring (omnidirectional) thermal image: the midpoint of the legs, from a fit of two
vertical cylinders to the ring below the horizon.

Why: the O-D ray of the TMF paper goes through "the person's centre", and the middle of a person's silhouette in
the ring image is not on it. The nearer of two legs subtends more angle than the farther one, so the middle of the
legs' joint azimuth range is off the bearing of their midpoint by up to ``(alpha_near - alpha_far) / 2``: 0.2-0.3
degrees at 1.4 m here, 5-7 mm of the O-D fusion's range error. Seen from a robot's camera the two legs overlap
most of the time (the hip line is within 40 degrees of the line of sight), so they cannot be measured one by one as
:mod:`perception.stereo_legs` does in a perspective image. Below the horizon, though, the ring image shows more
than two edges: a camera above the floor sees each foot end at a depression set by its range (the floor hides a
leg below the ray), and the nearer foot lower in the ring, with its round front, so the two legs' ranges and
bearings all shape the image.

Model (every quantity in the camera's horizontal plane, azimuths in the image's angle ``atan2(v - cy, u - cx)``,
which is the world's azimuth mirrored, so distances and tangents hold): the camera sits at height ``h`` on a vertical
mirror axis, and a ring radius is one elevation; a ray at depression ``d`` meets the floor at horizontal distance
``S = h / tan(d)``. A vertical cylinder standing on the floor, taller than the camera, with its axis at range ``D``
and azimuth ``theta`` and radius ``R``, covers in that ray's row the azimuths ``theta +- beta``:
``beta = asin(R / D)`` where its whole width is nearer than ``S`` (``S >= sqrt(D^2 - R^2)``), the foot's front
``beta = acos((S^2 + D^2 - R^2) / (2 S D))`` where only the front is (``D - R < S``), nothing nearer. The union of
the two legs' intervals, as a coverage per polar cell, blurred by the image's blur and scaled between each row's
background level and one warm level, is fitted to the ring image sampled on a polar grid (least squares, scipy),
from the best few of several starts of the hip line's orientation. The two cylinders have one radius (two legs of
one person); the result is the bearing of the midpoint of their axes.

Two thinner legs side by side would explain one leg's silhouette as well, so axes closer than two radii are
penalised (legs do not pass through each other). Where the farther leg hides wholly behind the nearer one (the hip
line within a few degrees of the line of sight) its bearing is free within the nearer leg's shadow: a weak prior
puts it behind the nearer leg's axis, and the fit says so (``far_hidden``) with the spread of the midpoint's bearing
over where the hidden leg can be (``centre_sd_rad``, about 0.2 degrees at 1.3 m), for the caller's covariance.
Elsewhere the image's sampling limits it: a camera whose every pixel samples one azimuth puts each vertical edge on a
sample boundary (the simulator's ring camera at one sample per 0.35-degree column: +-0.18 degrees); with pixels that
integrate the light over their footprint the fit is within a few hundredths of a degree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import optimize

from perception.cameras import camera_from_info

STEP_DEG = 0.2  # polar grid: azimuth step (the ring's pixel is 0.4 degrees at the horizon, 0.7 at the feet here)
ROW_PX = 1.0  # polar grid: radial step in ring pixels
TOP_MARGIN_PX = 4.0  # rows start this far inside the horizon: above it the torso's blur reaches in
SIDE_PAD_DEG = 4.0  # the polar patch reaches this far beyond the legs' azimuth range on both sides
BACKGROUND_DEG = 2.0  # each row's background level: the median of this much azimuth at both ends of the patch
BELOW_FEET_PX = 6.0  # rows kept below the lowest warm row (the feet's blur)
START_RADIUS_M = 0.065  # a start's leg radius and half-spacing (a start only: both are fitted)
START_HALF_SPACING_M = 0.10
START_ORIENTATIONS_DEG = tuple(range(0, 180, 20))  # the hip line's orientation to the line of sight, per start
# A weak prior on the legs' angular separation, as a residual in grey levels per radian: 2 grey levels (the image's
# noise) at 3 degrees. The images outweigh it wherever they show the farther leg; where it hides wholly behind the
# nearer one (its bearing free within the nearer leg's width), it puts the farther leg behind the nearer one's axis,
# the middle of where it can be, instead of wherever the optimiser stopped (up to 0.4 degrees off).
HIDDEN_LEG_PRIOR = 2.0 / math.radians(3.0)
# Two thinner legs side by side explain a single leg's silhouette as well as one: they would have to pass through
# each other. Axes closer than two radii cost this many grey levels per metre (20 per millimetre).
OVERLAP_PENALTY = 2e4
MAX_RMS_FRACTION = 0.2  # a fit whose rms residual exceeds this fraction of the legs' contrast is refused
HIDDEN_EXPOSED_PX = 0.5  # the farther leg is hidden where it shows less than this beside the nearer (at the horizon)
MAX_HIDDEN_SPACING_M = 0.4  # a hidden leg is at most this far behind the nearer one (a stance, mid-stride)


@dataclass(frozen=True)
class RingLegsFit:
    azimuths_rad: np.ndarray  # (2,) each leg's axis, image angle atan2(v - cy, u - cx)
    ranges_m: np.ndarray  # (2,) each axis's horizontal range from the camera's centre
    radius_m: float
    centre_azimuth_rad: float  # the bearing of the midpoint of the two axes
    centre_range_m: float
    rms: float  # residual grey levels
    contrast: float  # fitted warm level minus the rows' median background
    n_rows: int
    far_hidden: bool  # the farther leg shows less than HIDDEN_EXPOSED_PX beside the nearer one: its bearing is a guess
    centre_sd_rad: float  # where it hides, the spread of the midpoint's bearing over where it can be; else 0


def cylinder_half_widths(range_m: float, radius_m: float, floor_m: np.ndarray) -> np.ndarray:
    """Per row, the half-width (radians) of a vertical cylinder's visible azimuths; -1 where the floor hides it.

    ``floor_m``: per row, the horizontal distance at which that row's ray meets the floor.
    """
    d, r = float(range_m), float(radius_m)
    s = np.asarray(floor_m, dtype=np.float64)
    alpha = math.asin(min(r / d, 0.999999))
    with np.errstate(invalid="ignore", divide="ignore"):
        dome = np.arccos(np.clip((s * s + d * d - r * r) / (2.0 * s * d), -1.0, 1.0))
    return np.where(s >= math.sqrt(max(d * d - r * r, 0.0)), alpha, np.where(s > d - r, dome, -1.0))


def _union_coverage(a: np.ndarray, step: float, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Coverage (0..1) of each polar cell (rows, azimuths) by the union of two intervals per row: lo, hi (rows, 2)."""
    c_lo, c_hi = a[None, :] - step / 2.0, a[None, :] + step / 2.0

    def overlap(i0: np.ndarray, i1: np.ndarray) -> np.ndarray:
        return np.clip(np.minimum(i1[:, None], c_hi) - np.maximum(i0[:, None], c_lo), 0.0, None)

    both = overlap(np.maximum(lo[:, 0], lo[:, 1]), np.minimum(hi[:, 0], hi[:, 1]))
    return (overlap(lo[:, 0], hi[:, 0]) + overlap(lo[:, 1], hi[:, 1]) - both) / step


@dataclass(frozen=True)
class _Patch:
    a: np.ndarray  # (cols,) azimuths
    floor_m: np.ndarray  # (rows,) each row's floor distance
    grey: np.ndarray  # (rows, cols) the ring image sampled on the grid
    background: np.ndarray  # (rows,)
    sigma_cols: float
    sigma_rows: float

    def predict(self, q: np.ndarray) -> np.ndarray:
        t1, d1, t2, d2, r, warm = q
        lo, hi = np.zeros((len(self.floor_m), 2)), np.zeros((len(self.floor_m), 2))
        for k, (t, d) in enumerate(((t1, d1), (t2, d2))):
            b = cylinder_half_widths(max(d, 1e-3), max(r, 1e-4), self.floor_m)
            lo[:, k], hi[:, k] = np.where(b >= 0, t - b, t), np.where(b >= 0, t + b, t)
        cov = _union_coverage(self.a, float(self.a[1] - self.a[0]), lo, hi)
        cov = cv2.GaussianBlur(cov, (0, 0), sigmaX=self.sigma_cols, sigmaY=self.sigma_rows,
                               borderType=cv2.BORDER_REPLICATE)
        return self.background[:, None] + (warm - self.background[:, None]) * cov

    def residual(self, q: np.ndarray) -> np.ndarray:
        prior = HIDDEN_LEG_PRIOR * (q[0] - q[2])
        gap = math.hypot(q[1] * math.cos(q[0]) - q[3] * math.cos(q[2]), q[1] * math.sin(q[0]) - q[3] * math.sin(q[2]))
        overlap = OVERLAP_PENALTY * max(0.0, 2.0 * q[4] - gap)  # two legs cannot pass through each other
        return np.append((self.predict(q) - self.grey).ravel(), [prior, overlap])


def _horizon_radius(info) -> float:
    uv, _ = camera_from_info(info).project(np.array([[1.0, 0.0, 0.0]]))
    return float(np.hypot(uv[0, 0] - info.cx, uv[0, 1] - info.cy))


def _patch(image: np.ndarray, info, az_lo: float, az_hi: float, r_h: float,
           blur_px: float) -> tuple[_Patch, int] | None:
    """The polar patch over the legs (``r_h``: the horizon's ring radius) and the index of its lowest warm row; None
    where it leaves the ring."""
    pad = math.radians(SIDE_PAD_DEG)
    a = np.arange(az_lo - pad, az_hi + pad, math.radians(STEP_DEG))
    r = np.arange(r_h - TOP_MARGIN_PX, 1.0, -ROW_PX)
    rays = camera_from_info(info).lift(np.stack([info.cx + r, np.full_like(r, info.cy)], axis=1))
    depression = np.arcsin(np.clip(rays[:, 2], -1.0, 1.0))
    keep = depression > math.radians(0.5)
    r, depression = r[keep], depression[keep]
    if len(r) < 8 or len(a) < 8:
        return None
    mx = (info.cx + r[:, None] * np.cos(a)[None, :]).astype(np.float32)
    my = (info.cy + r[:, None] * np.sin(a)[None, :]).astype(np.float32)
    grey = cv2.remap(image.astype(np.float32), mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                     borderValue=-1.0)
    k = max(2, int(round(BACKGROUND_DEG / STEP_DEG)))
    background = np.median(np.concatenate([grey[:, :k], grey[:, -k:]], axis=1), axis=1)
    level = float(np.median(background))
    threshold = level + 0.5 * (float(np.percentile(grey, 99)) - level)
    warm_rows = np.flatnonzero((grey[:, k:-k] > threshold).any(axis=1))
    if len(warm_rows) < 8:
        return None
    last = int(warm_rows.max()) + int(round(BELOW_FEET_PX / ROW_PX)) + 1
    if last > len(r):
        return None  # the feet are at or past the ring's inner edge
    grey, background, r, depression = grey[:last], background[:last], r[:last], depression[:last]
    if np.any(grey < 0) or np.any(background <= 0):
        return None  # the patch leaves the image or the ring (black outside it)
    floor_m = float(info.mount_m[2]) / np.tan(depression)
    patch = _Patch(a, floor_m, grey, background, blur_px / float(np.median(r)) / float(a[1] - a[0]), blur_px / ROW_PX)
    return patch, int(warm_rows.max())


def fit_ring_legs(image: np.ndarray, info, azimuth_range: tuple[float, float], blur_px: float = 1.0,
                  n_starts: int = 2, radius_bounds_m: tuple[float, float] = (0.02, 0.25),
                  max_spacing_m: float = 1.0) -> RingLegsFit | None:
    """Fit two legs to ``image`` (grey uint8 ring image of the omni camera ``info``) within ``azimuth_range`` (image
    angles, radians, ``lo < hi`` unwrapped: where the warm legs are); None where there is no plausible fit.

    ``blur_px``: the image's blur (Gaussian sigma, ring pixels); ``n_starts``: how many of the starts, best first by
    their initial residual, are optimised; a fit outside ``radius_bounds_m``, with the legs more than
    ``max_spacing_m`` apart, or with an rms residual above ``MAX_RMS_FRACTION`` of the contrast is refused.
    """
    if info.model != "omni":
        raise ValueError(f"fit_ring_legs needs an omni camera, got model {info.model!r}")
    if not float(info.mount_m[2]) > 0:
        raise ValueError(f"fit_ring_legs needs the camera above the floor, got mount height {info.mount_m[2]!r}")
    lo, hi = (float(v) for v in azimuth_range)
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise ValueError(f"azimuth_range must be two finite angles lo < hi, got {azimuth_range!r}")
    r_h = _horizon_radius(info)
    got = _patch(np.asarray(image), info, lo, hi, r_h, blur_px)
    if got is None:
        return None
    patch, apex_row = got
    d0 = float(patch.floor_m[apex_row]) + START_RADIUS_M  # the nearest foot's front is the lowest warm row
    c0 = 0.5 * (lo + hi)
    warm0 = float(np.percentile(patch.grey, 99))
    # half-spacings to start from: a standing person's, and what the azimuth range spans across the line of sight
    # (mid-stride the legs are up to 0.4 m apart)
    spread = 0.5 * ((hi - lo) * d0 - 2.0 * START_RADIUS_M)
    spacings = {START_HALF_SPACING_M, max(START_HALF_SPACING_M, spread)}
    starts = []
    for psi in np.radians(START_ORIENTATIONS_DEG):
        for half in spacings:
            along, across = half * math.cos(psi), half * math.sin(psi)
            dc = d0 + abs(along)
            q0 = np.array([c0 + across / dc, dc - along, c0 - across / dc, dc + along, START_RADIUS_M, warm0])
            starts.append((float(np.sum(patch.residual(q0) ** 2)), q0))
    starts.sort(key=lambda s_q: s_q[0])
    best = None
    for _, q0 in starts[:max(1, int(n_starts))]:
        res = optimize.least_squares(patch.residual, q0, x_scale=[0.01, 0.05, 0.01, 0.05, 0.01, 10.0], method="lm",
                                     diff_step=1e-4, max_nfev=200, xtol=1e-4, ftol=1e-4)
        if np.all(np.isfinite(res.x)) and (best is None or res.cost < best.cost):
            best = res
    if best is None:
        return None
    t1, d1, t2, d2, r, warm = (float(v) for v in best.x)
    contrast = warm - float(np.median(patch.background))
    rms = math.sqrt(float(np.mean(best.fun[:-2] ** 2)))
    axes = np.array([[d1 * math.cos(t1), d1 * math.sin(t1)], [d2 * math.cos(t2), d2 * math.sin(t2)]])
    spacing = float(np.linalg.norm(axes[0] - axes[1]))
    if (not radius_bounds_m[0] <= r <= radius_bounds_m[1] or min(d1, d2) <= r or spacing > max_spacing_m
            or contrast <= 0 or rms > MAX_RMS_FRACTION * contrast):
        return None
    mid = axes.mean(axis=0)
    hidden, sd = _hidden_far_leg(np.array([t1, t2]), np.array([d1, d2]), r, r_h)
    return RingLegsFit(azimuths_rad=np.array([t1, t2]), ranges_m=np.array([d1, d2]), radius_m=r,
                       centre_azimuth_rad=float(math.atan2(mid[1], mid[0])), centre_range_m=float(np.hypot(*mid)),
                       rms=rms, contrast=contrast, n_rows=int(patch.grey.shape[0]), far_hidden=hidden,
                       centre_sd_rad=sd)


def _hidden_far_leg(azimuths: np.ndarray, ranges: np.ndarray, radius: float, r_horizon: float) -> tuple[bool, float]:
    """Whether the farther leg hides behind the nearer one, and then the spread of the midpoint's bearing.

    A hidden leg's bearing is anywhere within ``alpha_near - alpha_far`` of the nearer leg's, and its range anywhere
    up to ``MAX_HIDDEN_SPACING_M`` behind it; the midpoint's bearing moves by about half the leg's, so it is uniform
    over ``+-b / 2`` with ``b`` the widest offset: standard deviation ``b / (2 sqrt(3))``.
    """
    near, far = (0, 1) if ranges[0] <= ranges[1] else (1, 0)
    a_n = math.asin(min(radius / ranges[near], 1.0))
    a_f = math.asin(min(radius / ranges[far], 1.0))
    exposed = (max(0.0, azimuths[far] + a_f - azimuths[near] - a_n)
               + max(0.0, azimuths[near] - a_n - azimuths[far] + a_f))
    if exposed * r_horizon >= HIDDEN_EXPOSED_PX:
        return False, 0.0
    b = a_n - math.asin(min(radius / (ranges[near] + MAX_HIDDEN_SPACING_M), 1.0))
    return True, b / (2.0 * math.sqrt(3.0))
