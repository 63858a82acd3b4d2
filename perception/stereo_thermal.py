"""Stereo IR person range: minimum-eigenvalue features matched along the rows of a rectified thermal pair.

Benli, Spidalieri, Motai (TMF), Section III-B: feature points of the person are detected in the
left image (Matlab's min-eigen features, here ``cv2.goodFeaturesToTrack(useHarrisDetector=False)``),
matched into the right image, and every matched point gives a depth by eq. (3), read with the
erratum ``Z = f * B / (x_l - x_r)`` (f in pixels, B the baseline in metres). The count of matched
features is what the paper's reliability weights (eq. 6) are built from.

Matching is block matching along the row (normalised cross-correlation over the disparity range,
a few rows of vertical slack for imperfect rectification, parabolic sub-pixel peak), with the
matched patches' mean grey level and contrast compared (thermal grey is radiometric, so a cold
edge must not stand in for a warm one, which NCC alone would allow), a uniqueness test
(repetitive structures, such as two legs a baseline apart, are refused) and a left-right
consistency check (the right patch, searched back in the left image, must land on the feature it
came from). Per-feature depths are combined robustly: median, MAD outlier rejection, median of
the inliers. Features are taken on the warm (Otsu) pixels of the box: the person's heat signature.

``StereoConfig(centre="legs")`` then places the person at the midpoint of the two legs' axes, triangulated
from their silhouettes (:mod:`perception.stereo_legs`), with the features' depth as the first range that pairs
the two images' edges; where the box does not show two legs (one hidden behind the other, a cut leg, the
right camera occluded from both legs) it keeps the features' median; where the right camera sees one leg only,
that leg's range and the other's left-image width place both (``legs_one_range``). The features' median is a body
point, not the body's centre: on a turned person at 0.76 m they can all sit on the far leg's edge, 32 mm behind the
centre.

Frames: ``point_cam`` is in the left camera's optical frame (OpenCV: x right, y down, z forward =
depth), like :mod:`perception.cameras`; ``point_body`` is the same point in the robot body frame
(x forward, y left, z up), through ``mount_rotation`` and ``CameraInfo.mount_m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from numbers import Real

import cv2
import numpy as np

from perception.cameras import mount_rotation
from perception.frames import Box, CameraInfo, box_pixels
from perception.stereo_legs import LegsFit, fit_legs

MAD_TO_SIGMA = 1.4826


@dataclass(frozen=True)
class StereoConfig:
    max_features: int = 100  # goodFeaturesToTrack maxCorners
    quality_level: float = 0.01  # relative to the best minimum eigenvalue in the box
    min_distance_px: float = 4.0  # between features
    feature_block: int = 5  # eigenvalue neighbourhood (blockSize)
    max_disparity_px: float = 280.0  # f B / Z_min: 0.49 m for f = 686 px, B = 0.2 m
    min_disparity_px: float = 2.0  # f B / Z_max: 69 m, i.e. refuse the far background only
    max_vertical_px: float = 1.0  # rectified pair: a match must lie within this many rows
    lk_window: int = 11  # side of the square patch compared between the images (odd)
    min_score: float = 0.8  # normalised cross-correlation a match must reach
    uniqueness: float = 0.03  # best NCC must beat the best outside +-lk_window/2 by this much
    lr_tolerance_px: float = 1.0  # left-right check: back-match within this of the feature
    max_level_diff: float = 20.0  # thermal grey levels are radiometric: matched patches' means within this
    max_contrast_ratio: float = 2.0  # and their standard deviations within this factor
    mad_k: float = 3.0  # inliers: |Z - median| <= mad_k * 1.4826 * MAD
    mad_floor: float = 0.01  # MAD never below this fraction of the median depth
    min_matches: int = 5  # fewer inliers than this: invalid
    warm_only: bool = True  # features only on the warm pixels of the box (Otsu threshold), dilated
    warm_dilate_px: int = 3
    centre: str = "features"  # "features": the paper's median of the matched features; "legs": see the module doc
    legs_min_rows: int = 8  # rows that must show both legs (and each used right-image edge)
    legs_tolerance: float = 0.25  # a right-image edge pairs within this fraction of the features' disparity
    legs_radius_m: tuple[float, float] = (0.02, 0.25)  # a leg's plausible radius
    legs_spacing_m: tuple[float, float] = (0.05, 1.0)  # plausible distance between the two legs' axes
    # one leg ranged by the right image is enough (the other hidden from it, by a pole say): the hidden one is placed
    # by its left-image width at the ranged leg's radius (perception.stereo_legs.fit_legs)
    legs_one_range: bool = True

    def __post_init__(self) -> None:
        def need(ok: bool, msg: str) -> None:
            if not ok:
                raise ValueError(f"StereoConfig: {msg}")

        for name in ("max_features", "feature_block", "lk_window", "min_matches", "warm_dilate_px", "legs_min_rows"):
            v = getattr(self, name)
            need(isinstance(v, (int, np.integer)) and not isinstance(v, bool), f"{name} must be an int, got {v!r}")
        for name in ("quality_level", "min_distance_px", "max_disparity_px", "min_disparity_px", "max_vertical_px",
                     "min_score", "uniqueness", "lr_tolerance_px", "max_level_diff", "max_contrast_ratio", "mad_k",
                     "mad_floor", "legs_tolerance"):
            v = getattr(self, name)
            need(isinstance(v, Real) and not isinstance(v, bool) and math.isfinite(v),
                 f"{name} must be a finite number, got {v!r}")
        need(self.max_features >= 1, f"max_features must be >= 1, got {self.max_features}")
        need(0.0 < self.quality_level < 1.0, f"quality_level must be in (0, 1), got {self.quality_level}")
        need(self.min_distance_px >= 0.0, f"min_distance_px must be >= 0, got {self.min_distance_px}")
        need(self.feature_block >= 3, f"feature_block must be >= 3, got {self.feature_block}")
        need(self.min_disparity_px > 0.0, f"min_disparity_px must be > 0 (eq. 3 divides by it), "
             f"got {self.min_disparity_px}")
        need(self.max_disparity_px > self.min_disparity_px,
             f"max_disparity_px ({self.max_disparity_px}) must exceed min_disparity_px ({self.min_disparity_px})")
        need(self.max_vertical_px >= 0.0, f"max_vertical_px must be >= 0, got {self.max_vertical_px}")
        need(self.lk_window >= 3 and self.lk_window % 2 == 1, f"lk_window must be odd and >= 3, got {self.lk_window}")
        need(-1.0 <= self.min_score <= 1.0, f"min_score must be in [-1, 1], got {self.min_score}")
        need(self.uniqueness >= 0.0, f"uniqueness must be >= 0, got {self.uniqueness}")
        need(self.lr_tolerance_px > 0.0, f"lr_tolerance_px must be > 0, got {self.lr_tolerance_px}")
        need(self.max_level_diff > 0.0, f"max_level_diff must be > 0, got {self.max_level_diff}")
        need(self.max_contrast_ratio >= 1.0, f"max_contrast_ratio must be >= 1, got {self.max_contrast_ratio}")
        need(self.mad_k > 0.0, f"mad_k must be > 0, got {self.mad_k}")
        need(self.mad_floor >= 0.0, f"mad_floor must be >= 0, got {self.mad_floor}")
        need(self.min_matches >= 1, f"min_matches must be >= 1, got {self.min_matches}")
        need(self.warm_dilate_px >= 0, f"warm_dilate_px must be >= 0, got {self.warm_dilate_px}")
        need(isinstance(self.legs_one_range, bool),
             f"legs_one_range must be True or False, got {self.legs_one_range!r}")
        need(self.centre in ("features", "legs"), f"centre must be 'features' or 'legs', got {self.centre!r}")
        need(self.legs_min_rows >= 1, f"legs_min_rows must be >= 1, got {self.legs_min_rows}")
        need(0.0 < self.legs_tolerance < 0.5, f"legs_tolerance must be in (0, 0.5) (two legs can be a baseline "
             f"apart: a wider window pairs the wrong leg), got {self.legs_tolerance}")
        for name in ("legs_radius_m", "legs_spacing_m"):
            lo_hi = getattr(self, name)
            need(isinstance(lo_hi, tuple) and len(lo_hi) == 2
                 and all(isinstance(v, Real) and not isinstance(v, bool) and math.isfinite(v) for v in lo_hi)
                 and 0.0 < lo_hi[0] < lo_hi[1], f"{name} must be a (low, high) pair with 0 < low < high, got {lo_hi!r}")


@dataclass(frozen=True)
class StereoResult:
    point_cam: np.ndarray | None  # (3,) left optical frame (x right, y down, z forward), metres
    depth_m: float | None  # robust Z (along the optical axis)
    n_features: int  # features detected in the box of the left image
    n_matched: int  # features matched into the right image and passing the disparity filters
    disparities: np.ndarray  # (n_matched,) x_l - x_r in pixels
    valid: bool
    reason: str  # "ok" (or "ok: the legs' midpoint (...)" without the features' median), or why not
    n_inliers: int = 0  # matches kept by the MAD test (the count behind the paper's reliability weights)
    inliers: np.ndarray = field(default_factory=lambda: np.zeros(0, bool))  # (n_matched,)
    points_left: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))  # (n_matched, 2) pixels
    points_right: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    point_body: np.ndarray | None = None  # (3,) robot body frame (x forward, y left, z up)
    depth_spread_m: float | None = None  # 1.4826 * MAD of the inlier depths
    legs: LegsFit | None = None  # the legs' fit, with centre="legs" when it succeeded
    # (3,) the features' median point, also when the legs' replaced it; None when too few features for it (the legs'
    # midpoint alone, with centre="legs")
    features_point_cam: np.ndarray | None = None
    features_point_body: np.ndarray | None = None  # (3,) the same in the body frame

    @property
    def centre_method(self) -> str:
        """What ``point_cam`` is: "features" (their median) or "legs" (the legs' midpoint)."""
        return "features" if self.legs is None else "legs"


def depth_from_disparity(d_px, f_px: float, baseline_m: float, doffs_px: float = 0.0) -> np.ndarray:
    """TMF eq. (3) with the erratum and the rectified principal points' offset: Z = f B / (d + doffs), with
    ``doffs = cx_right - cx_left`` (0 for two cameras with one principal point, as the simulator's; Middlebury's
    ``doffs``, where leaving it out is 67-73 % off). d + doffs <= 0 (or NaN) gives NaN. Vectorised over ``d_px``."""
    f, b, off = float(f_px), float(baseline_m), float(doffs_px)
    if not (math.isfinite(f) and f > 0):
        raise ValueError(f"f_px must be a positive finite number, got {f_px!r}")
    if not (math.isfinite(b) and b > 0):
        raise ValueError(f"baseline_m must be a positive finite number, got {baseline_m!r}")
    if not math.isfinite(off):
        raise ValueError(f"doffs_px must be a finite number, got {doffs_px!r}")
    d = np.asarray(d_px, dtype=np.float64) + off
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(d > 0, f * b / np.where(d > 0, d, 1.0), np.nan)


def _check_image(img, name: str) -> np.ndarray:
    if not isinstance(img, np.ndarray):
        raise TypeError(f"{name} must be a numpy array, got {type(img).__name__}")
    if img.ndim == 3 and img.shape[2] == 1:
        img = img[:, :, 0]
    if img.ndim != 2:
        raise ValueError(f"{name} must be a grey (H, W) thermal image, got shape {img.shape}")
    if img.dtype != np.uint8:
        raise ValueError(f"{name} must be uint8, got {img.dtype}")
    if min(img.shape) < 8:
        raise ValueError(f"{name} is too small: {img.shape}")
    return np.ascontiguousarray(img)


def _check_box(box) -> tuple[float, float, float, float]:
    if box is None or isinstance(box, (str, bytes)) or not hasattr(box, "__len__") or len(box) != 4:
        raise TypeError(f"box must be (x, y, w, h), got {box!r}")
    vals = []
    for v in box:
        if isinstance(v, bool) or not isinstance(v, Real) or not math.isfinite(float(v)):
            raise ValueError(f"box values must be finite numbers, got {box!r}")
        vals.append(float(v))
    if vals[2] <= 0 or vals[3] <= 0:
        raise ValueError(f"box width and height must be > 0, got {box!r}")
    return vals[0], vals[1], vals[2], vals[3]


def _result(n_features: int, reason: str, **kw) -> StereoResult:
    return StereoResult(point_cam=None, depth_m=None, n_features=n_features, n_matched=kw.pop("n_matched", 0),
                        disparities=kw.pop("disparities", np.zeros(0)), valid=False, reason=reason, **kw)


def _subpixel(scores: np.ndarray, i: int) -> float:
    if 0 < i < len(scores) - 1:
        a, b, c = float(scores[i - 1]), float(scores[i]), float(scores[i + 1])
        den = a - 2.0 * b + c
        if den < 0:
            return float(np.clip(0.5 * (a - c) / den, -0.5, 0.5))
    return 0.0


def _row_match(src: np.ndarray, dst: np.ndarray, x: int, y: int, lo: int, hi: int, r: int, v: int,
               cfg: StereoConfig) -> tuple[float, float] | None:
    """Best match in ``dst`` of the patch of ``src`` at (x, y), its column in [x - hi, x - lo] (``lo`` may be
    negative, for the right-to-left search) and its row within +-v. Returns (x, y) in ``dst`` or None."""
    h, w = src.shape
    if x - r < 0 or x + r >= w or y - r < 0 or y + r >= h:
        return None
    c0, c1 = max(x - hi - r, 0), min(x - lo + r, w - 1)
    r0, r1 = max(y - v - r, 0), min(y + v + r, h - 1)
    if c1 - c0 < 2 * r or r1 - r0 < 2 * r:
        return None
    tmpl = src[y - r:y + r + 1, x - r:x + r + 1]
    t_mean, t_std = cv2.meanStdDev(tmpl)
    t_mean, t_std = float(t_mean[0, 0]), float(t_std[0, 0])
    if t_std < 1.0:  # flat patch: NCC is noise
        return None
    strip = dst[r0:r1 + 1, c0:c1 + 1]
    res = cv2.matchTemplate(strip, tmpl, cv2.TM_CCOEFF_NORMED)
    res = np.nan_to_num(res, nan=-1.0)
    iy, ix = np.unravel_index(int(np.argmax(res)), res.shape)
    best = float(res[iy, ix])
    if best < cfg.min_score:
        return None
    row = res[iy]
    others = np.concatenate([row[:max(ix - r, 0)], row[ix + r + 1:]])
    if others.size and best - float(others.max()) < cfg.uniqueness:
        return None
    m_mean, m_std = cv2.meanStdDev(strip[iy:iy + 2 * r + 1, ix:ix + 2 * r + 1])
    m_mean, m_std = float(m_mean[0, 0]), float(m_std[0, 0])
    if abs(m_mean - t_mean) > cfg.max_level_diff or not (
            t_std <= cfg.max_contrast_ratio * m_std and m_std <= cfg.max_contrast_ratio * t_std):
        return None
    return c0 + r + ix + _subpixel(row, ix), r0 + r + iy + _subpixel(res[:, ix], iy)


def _warm_mask(left: np.ndarray, x0: int, y0: int, x1: int, y1: int, cfg: StereoConfig) -> np.ndarray:
    mask = np.zeros(left.shape, np.uint8)
    roi = left[y0:y1, x0:x1]
    if cfg.warm_only:
        _, hot = cv2.threshold(roi, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
        if cfg.warm_dilate_px > 0:
            k = 2 * cfg.warm_dilate_px + 1
            hot = cv2.dilate(hot, np.ones((k, k), np.uint8))
        mask[y0:y1, x0:x1] = hot
    else:
        mask[y0:y1, x0:x1] = 255
    return mask


def locate_person(left, right, box: Box, info_left: CameraInfo, baseline_m: float,
                  config: StereoConfig | None = None, doffs_px: float = 0.0) -> StereoResult:
    """Range and 3-D position of the person inside ``box`` (x, y, w, h, left-image pixels) of a rectified pair.

    ``left``/``right``: grey uint8 images of the same size as ``info_left``; the right camera sits
    ``baseline_m`` to the right of the left one, its principal point ``doffs_px`` to the right of the left
    camera's (``cx_right - cx_left``; depth is f B / (d + doffs)). Wrong types, shapes or calibration raise
    TypeError or ValueError; a box off the image, too few features or too few consistent matches (the person
    hidden from one camera) give ``valid=False`` with the reason. ``disparities`` are the images' own,
    ``x_left - x_right``.
    """
    cfg = StereoConfig() if config is None else config
    if not isinstance(cfg, StereoConfig):
        raise TypeError(f"config must be a StereoConfig, got {type(cfg).__name__}")
    if not isinstance(info_left, CameraInfo):
        raise TypeError(f"info_left must be a CameraInfo, got {type(info_left).__name__}")
    if info_left.model != "pinhole":
        raise ValueError(f"stereo needs a pinhole (rectified) camera, got model {info_left.model!r}")
    if not (info_left.fx > 0 and info_left.fy > 0 and math.isfinite(info_left.fx) and math.isfinite(info_left.fy)):
        raise ValueError(f"info_left focal lengths must be positive, got fx={info_left.fx}, fy={info_left.fy}")
    if isinstance(baseline_m, bool) or not isinstance(baseline_m, Real) or not (
            math.isfinite(baseline_m) and baseline_m > 0):
        raise ValueError(f"baseline_m must be a positive finite number, got {baseline_m!r}")
    if isinstance(doffs_px, bool) or not isinstance(doffs_px, Real) or not math.isfinite(doffs_px):
        raise ValueError(f"doffs_px must be a finite number, got {doffs_px!r}")
    left = _check_image(left, "left")
    right = _check_image(right, "right")
    if left.shape != right.shape:
        raise ValueError(f"left {left.shape} and right {right.shape} images differ in size")
    if left.shape != (info_left.height, info_left.width):
        raise ValueError(f"images are {left.shape[1]}x{left.shape[0]} but info_left says "
                         f"{info_left.width}x{info_left.height}")
    bx, by, bw, bh = _check_box(box)

    x0, y0, x1, y1 = box_pixels((bx, by, bw, bh), left.shape[1], left.shape[0])
    if x1 - x0 < 3 or y1 - y0 < 3:
        return _result(0, "box does not overlap the image")

    mask = _warm_mask(left, x0, y0, x1, y1, cfg)
    corners = cv2.goodFeaturesToTrack(left, maxCorners=cfg.max_features, qualityLevel=cfg.quality_level,
                                      minDistance=cfg.min_distance_px, mask=mask, blockSize=cfg.feature_block,
                                      useHarrisDetector=False)
    pts = np.zeros((0, 2)) if corners is None else corners.reshape(-1, 2).astype(np.float64)
    n_features = len(pts)
    if n_features == 0:
        return _result(0, "no features in the box")

    r = cfg.lk_window // 2
    v = int(math.ceil(cfg.max_vertical_px))
    # the config's disparity bounds are f B / Z: the images' own disparities are those less doffs
    lo, hi = int(math.floor(cfg.min_disparity_px - doffs_px)), int(math.ceil(cfg.max_disparity_px - doffs_px))
    pl, pr = [], []
    for xf, yf in pts:
        xi, yi = int(round(xf)), int(round(yf))
        m = _row_match(left, right, xi, yi, lo, hi, r, v, cfg)
        if m is None:
            continue
        xr, yr = m
        back = _row_match(right, left, int(round(xr)), int(round(yr)), -hi, -lo, r, v, cfg)
        if back is None or abs(back[0] - xi) > cfg.lr_tolerance_px or abs(back[1] - yi) > cfg.max_vertical_px + 0.5:
            continue
        pl.append((float(xi), float(yi)))
        pr.append((xr, yr))
    pl_a = np.array(pl, dtype=np.float64).reshape(-1, 2)
    pr_a = np.array(pr, dtype=np.float64).reshape(-1, 2)
    d = pl_a[:, 0] - pr_a[:, 0]
    keep = ((d + doffs_px >= cfg.min_disparity_px) & (d + doffs_px <= cfg.max_disparity_px)
            & (np.abs(pl_a[:, 1] - pr_a[:, 1]) <= cfg.max_vertical_px))
    pl_a, pr_a, d = pl_a[keep], pr_a[keep], d[keep]
    n_matched = len(d)
    common = dict(n_matched=n_matched, disparities=d, points_left=pl_a, points_right=pr_a)
    box_t = (bx, by, bw, bh)
    if n_matched < cfg.min_matches:
        return _legs_only(left, right, box_t, info_left, baseline_m, doffs_px, d, cfg, n_features,
                          f"{n_matched} matched features, fewer than min_matches={cfg.min_matches}",
                          inliers=np.ones(n_matched, bool), n_inliers=n_matched, **common)

    z = depth_from_disparity(d, info_left.fx, baseline_m, doffs_px)
    med = float(np.median(z))
    mad = max(float(np.median(np.abs(z - med))), cfg.mad_floor * med)
    inl = np.abs(z - med) <= cfg.mad_k * MAD_TO_SIGMA * mad
    n_inl = int(inl.sum())
    if n_inl < cfg.min_matches:
        return _legs_only(left, right, box_t, info_left, baseline_m, doffs_px, d[inl], cfg, n_features,
                          f"{n_inl} consistent depths, fewer than min_matches={cfg.min_matches}",
                          inliers=inl, n_inliers=n_inl, **common)
    zi = z[inl]
    depth = float(np.median(zi))
    spread = MAD_TO_SIGMA * float(np.median(np.abs(zi - depth)))
    u, vv = np.median(pl_a[inl], axis=0)
    p_cam = np.array([(u - info_left.cx) * depth / info_left.fx, (vv - info_left.cy) * depth / info_left.fy, depth])
    p_features = p_cam
    legs = _legs(left, right, box_t, info_left, baseline_m, doffs_px, depth, cfg) if cfg.centre == "legs" else None
    if legs is not None:
        p_cam, depth = _legs_point(legs, info_left), float(legs.centre_xz[1])
    r_body, t_body = _body_transform(info_left)
    return StereoResult(point_cam=p_cam, depth_m=depth, n_features=n_features, n_matched=n_matched, disparities=d,
                        valid=True, reason="ok", n_inliers=n_inl, inliers=inl, points_left=pl_a, points_right=pr_a,
                        point_body=r_body @ p_cam + t_body, depth_spread_m=spread, legs=legs,
                        features_point_cam=p_features, features_point_body=r_body @ p_features + t_body)


def _legs_point(legs: LegsFit, info_left: CameraInfo) -> np.ndarray:
    x, z = (float(c) for c in legs.centre_xz)
    return np.array([x, (legs.row_px - info_left.cy) * z / info_left.fy, z])


def _body_transform(info_left: CameraInfo) -> tuple[np.ndarray, np.ndarray]:
    return mount_rotation(info_left.model, info_left.yaw_rad), np.asarray(info_left.mount_m, float)


def _legs_only(left, right, box, info_left: CameraInfo, baseline_m: float, doffs_px: float,
               hint_disparities: np.ndarray, cfg: StereoConfig, n_features: int, reason: str,
               **common) -> StereoResult:
    """Too few features for the paper's median, but with ``centre="legs"`` their disparities still hint the range
    the legs' fit pairs its edges at (the features sit on the legs' edges at close range, where a person turned
    away shows four corners or fewer): the legs' midpoint when they are found, else invalid with ``reason``."""
    d = hint_disparities[np.isfinite(hint_disparities) & (hint_disparities + doffs_px > 0)]
    if cfg.centre != "legs" or len(d) == 0:
        return _result(n_features, reason, **common)
    hint = float(np.median(depth_from_disparity(d, info_left.fx, baseline_m, doffs_px)))
    legs = _legs(left, right, box, info_left, baseline_m, doffs_px, hint, cfg)
    if legs is None:
        return _result(n_features, reason + "; the legs were not found either", **common)
    p_cam = _legs_point(legs, info_left)
    r_body, t_body = _body_transform(info_left)
    return StereoResult(point_cam=p_cam, depth_m=float(p_cam[2]), n_features=n_features, valid=True,
                        reason=f"ok: the legs' midpoint ({reason})", point_body=r_body @ p_cam + t_body, legs=legs,
                        **common)


def _legs(left, right, box, info_left: CameraInfo, baseline_m: float, doffs_px: float, depth_hint: float,
          cfg: StereoConfig) -> LegsFit | None:
    """The legs' fit when it is plausible (each radius and the axes' spacing within the config's bounds)."""
    fit = fit_legs(left, right, box, info_left.fx, info_left.cx, baseline_m, depth_hint, min_rows=cfg.legs_min_rows,
                   tolerance=cfg.legs_tolerance, one_range=cfg.legs_one_range, doffs_px=doffs_px)
    if fit is None:
        return None
    spacing = float(np.linalg.norm(fit.axes_xz[0] - fit.axes_xz[1]))
    r_lo, r_hi = cfg.legs_radius_m
    s_lo, s_hi = cfg.legs_spacing_m
    if not (np.all((fit.radii_m >= r_lo) & (fit.radii_m <= r_hi)) and s_lo <= spacing <= s_hi):
        return None
    return fit
