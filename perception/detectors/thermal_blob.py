"""The TMF paper's classical human detector for thermal grey images.

"The human target is selected ... with respect to the human body features such as size, height to
width ratio, and temperature"; "the human body ratio is used between the values of 1.7 to 2.0."
The steps:

1. hot regions. ``threshold="temperature"`` (default): pixels warmer than ``hot_c`` (27 C: clothed
   people show 29 C and more, rooms 16 to 26 C) through the camera's radiometric mapping
   ``thermal_range_c`` (the temperatures at grey 0 and 255; the simulator's is 14..44 C; set your
   camera's). ``"otsu"``: relative to the frame, Otsu's threshold but never less than
   ``min_contrast`` grey levels above the frame's median, so a frame with nothing warm is not split
   in two (for cameras with automatic gain, where grey levels are not temperatures). A number: a
   fixed grey level. With ``hysteresis`` the threshold only seeds regions, which then grow into
   adjacent pixels down to ``median + min_contrast``, so cooler clothing (legs) stays with the body;
2. morphology: opening (``open_px``) removes speckle noise, closing (``close_px``) joins limbs the
   blur split; a small blob just above a larger one (a head over the shoulders) joins it
   (``merge_gap``, a fraction of the larger one's height);
3. connected components, kept when their area is within ``min_area``..``max_area`` (pixels; below
   1, a fraction of the frame), their bounding box's height / width lies in ``aspect_range``
   (default: the paper's 1.7 to 2.0), their fill (pixels / box area) in ``fill_range`` and, when
   ``temp_range_c`` is set, their mean temperature in that window (people are warmer than the room
   and cooler than radiators and motors);
4. score: 0.3 + 0.7 x the mean of a heat term (how far the blob's mean is above the threshold)
   and a shape term (how close the ratio is to the middle of the range), so every accepted blob
   scores at least 0.3 and ``conf_threshold`` (default 0) rarely matters.

A blob touching the top or bottom border is cut, so it is held only to the ratio's upper bound;
one touching the left or right border only to its lower bound.

On the synthetic thermal data (runs/datasets/thermal, perspective and ring images) the paper's
1.7 to 2.0 is narrow: people seen side-on, partly hidden or cut by the frame have box ratios from
1.3 to 6, and ``aspect_range=(1.3, 6.0)`` (tuned on the train split) finds far more of them at
about the same precision; the paper's range stays the default because it is the paper's.

Omnidirectional ring images: when the frame is a ring (the four image corners are black, as the
simulated O-D camera and catadioptric cameras deliver; or ``ring=True``), pixels outside the ring
(grey <= 2) are left out of the threshold's statistics, and a person, who stands along a radius of
the ring, is measured along the radius (height) and across it (the arc length: width) around
``ring_center`` (the image centre unless given), against ``ring_aspect_range`` rather than
``aspect_range``. The ring squeezes elevation against azimuth by a factor that changes with the
radius and the mirror, so the paper's perspective ratio does not carry over: the ring range (0.5 to
6) is an empirical one and the ratio test is weak there; temperature and size do most of the work.
Heads are not merged in rings. The returned box is the axis-aligned box of the blob in the ring
image (what ring ground truth uses). A hot sensor disc in the ring's centre (the paper's camera
sees itself) is round and fails the ratio test.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from perception.detectors.base import Detection, DetectorError, check_fraction, check_frame, check_positive_int

PAPER_ASPECT_RANGE = (1.7, 2.0)  # TMF: "the human body ratio is used between the values of 1.7 to 2.0"


@dataclass(frozen=True)
class Blob:
    """A hot connected region and the features the filters judge it by."""

    box: tuple[int, int, int, int]  # x, y, w, h pixels
    area: int  # pixels in the blob
    fill: float  # area / box area
    mean_grey: float
    temp_c: float  # mean_grey through thermal_range_c
    ratio: float  # height / width; in a ring image, along the radius / across it
    ring: bool
    cut_h: bool  # touches the top or bottom border
    cut_w: bool  # touches the left or right border
    threshold: float  # the frame's hot threshold (grey)
    frame_fraction: float  # area / frame area


def _pair(name: str, value: Any, lo: float = 0.0) -> tuple[float, float]:
    if (not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 2
            or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
            or not lo <= value[0] <= value[1]):
        raise DetectorError(f"{name} must be a pair (low, high) with {lo} <= low <= high (got {value!r})")
    return (float(value[0]), float(value[1]))


class ThermalBlobDetector:
    """Hot, person-shaped blobs in a thermal grey image, labelled ``person``."""

    def __init__(self, threshold: str | float = "temperature", hot_c: float = 27.0,
                 thermal_range_c: Sequence[float] = (14.0, 44.0), min_contrast: float = 12.0,
                 hysteresis: bool = True, open_px: int = 3, close_px: int = 5,
                 min_area: float = 40, max_area: float = 0.9, merge_gap: float = 0.06,
                 aspect_range: Sequence[float] = PAPER_ASPECT_RANGE,
                 fill_range: Sequence[float] = (0.2, 1.0),
                 temp_range_c: Sequence[float] | None = (27.5, 37.0),
                 ring: bool | None = None, ring_center: Sequence[float] | None = None,
                 ring_aspect_range: Sequence[float] = (0.5, 6.0),
                 conf_threshold: float = 0.0, max_detections: int = 20) -> None:
        if isinstance(threshold, str):
            if threshold not in ("temperature", "otsu"):
                raise DetectorError(f"threshold must be 'temperature', 'otsu' or a grey level 0..255 "
                                    f"(got {threshold!r})")
        elif isinstance(threshold, bool) or not isinstance(threshold, int | float) or not 0 <= threshold <= 255:
            raise DetectorError(f"threshold must be 'temperature', 'otsu' or a grey level 0..255 (got {threshold!r})")
        self.thermal_range_c = _pair("thermal_range_c", thermal_range_c, lo=-300.0)
        if self.thermal_range_c[1] <= self.thermal_range_c[0]:
            raise DetectorError(f"thermal_range_c must have low < high (got {thermal_range_c!r})")
        if isinstance(hot_c, bool) or not isinstance(hot_c, int | float):
            raise DetectorError(f"hot_c must be a temperature in C (got {hot_c!r})")
        self.hot_c = float(hot_c)
        self.threshold: str | float = self.grey_of(self.hot_c) if threshold == "temperature" else threshold
        if isinstance(min_contrast, bool) or not isinstance(min_contrast, int | float) or min_contrast < 0:
            raise DetectorError(f"min_contrast must be grey levels >= 0 (got {min_contrast!r})")
        self.min_contrast = float(min_contrast)
        self.hysteresis = bool(hysteresis)
        for name, v in (("open_px", open_px), ("close_px", close_px)):
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise DetectorError(f"{name} must be a kernel size in pixels >= 0 (got {v!r})")
        self.open_px, self.close_px = open_px, close_px
        for name, v in (("min_area", min_area), ("max_area", max_area)):
            if isinstance(v, bool) or not isinstance(v, int | float) or v <= 0:
                raise DetectorError(f"{name} must be > 0: pixels, or a fraction of the frame below 1 (got {v!r})")
        self.min_area, self.max_area = float(min_area), float(max_area)
        if isinstance(merge_gap, bool) or not isinstance(merge_gap, int | float) or merge_gap < 0:
            raise DetectorError(f"merge_gap must be a fraction >= 0 of a blob's longer side (got {merge_gap!r})")
        self.merge_gap = float(merge_gap)
        self.aspect_range = _pair("aspect_range", aspect_range)
        self.ring_aspect_range = _pair("ring_aspect_range", ring_aspect_range)
        self.fill_range = _pair("fill_range", fill_range)
        if self.fill_range[1] > 1.0:
            raise DetectorError(f"fill_range must lie within [0, 1] (got {fill_range!r})")
        self.temp_range_c = None if temp_range_c is None else _pair("temp_range_c", temp_range_c, lo=-300.0)
        self.ring = ring
        if ring_center is not None and (
                not isinstance(ring_center, Sequence) or isinstance(ring_center, str) or len(ring_center) != 2
                or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in ring_center)):
            raise DetectorError(f"ring_center must be (x, y) pixels (got {ring_center!r})")
        self.ring_center = None if ring_center is None else (float(ring_center[0]), float(ring_center[1]))
        self.conf_threshold = check_fraction("conf_threshold", conf_threshold)
        self.max_detections = check_positive_int("max_detections", max_detections)
        self.names: tuple[str, ...] = ("person",)
        self.last_timings_ms: dict[str, float] = {"preprocess": 0.0, "inference": 0.0, "postprocess": 0.0}
        self.last_threshold: float | None = None

    def grey_of(self, temp_c: float) -> float:
        lo, hi = self.thermal_range_c
        return float(np.clip((temp_c - lo) * 255.0 / (hi - lo), 0, 255))

    def temp_of(self, grey: float) -> float:
        lo, hi = self.thermal_range_c
        return lo + float(grey) * (hi - lo) / 255.0

    def __repr__(self) -> str:
        return (f"ThermalBlobDetector(threshold={self.threshold!r}, aspect_range={self.aspect_range}, "
                f"ring_aspect_range={self.ring_aspect_range}, area=({self.min_area}, {self.max_area}))")

    # -- steps --------------------------------------------------------------------------------------------------
    @staticmethod
    def is_ring(grey: np.ndarray) -> bool:
        """A ring image: its four corners are black (nothing is imaged outside the ring)."""
        h, w = grey.shape
        k = max(2, min(h, w) // 40)
        corners = [grey[:k, :k], grey[:k, -k:], grey[-k:, :k], grey[-k:, -k:]]
        return min(h, w) >= 32 and all(float(c.max()) <= 2 for c in corners)

    def hot_mask(self, grey: np.ndarray, valid: np.ndarray | None) -> tuple[np.ndarray, float]:
        pixels = grey[valid] if valid is not None else grey.reshape(-1)
        if pixels.size == 0:
            return np.zeros_like(grey), 255.0
        median = float(np.median(pixels))
        floor = median + self.min_contrast
        if self.threshold == "otsu":
            otsu, _ = cv2.threshold(pixels.reshape(1, -1), 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
            thr = max(float(otsu), floor)
        else:
            thr = float(self.threshold)
        mask = (grey > thr).astype(np.uint8)
        if self.hysteresis and floor < thr:  # grow the hot seeds into adjacent warm pixels
            low = (grey > floor).astype(np.uint8)
            n, lab = cv2.connectedComponents(low, connectivity=8)
            seeded = np.zeros(n, bool)
            seeded[np.unique(lab[mask > 0])] = True
            seeded[0] = False
            mask = seeded[lab].astype(np.uint8)
        if valid is not None:
            mask[~valid] = 0
        if self.open_px > 1:
            mask = cv2.morphologyEx(mask, cv2.MORPH_OPEN, np.ones((self.open_px, self.open_px), np.uint8))
        if self.close_px > 1:
            mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, np.ones((self.close_px, self.close_px), np.uint8))
        return mask, thr

    def candidates(self, image: np.ndarray) -> list[Blob]:
        """Every hot blob in the frame with what the filters look at (for tuning and for asking why)."""
        image = check_frame(image, "thermal_blob")
        grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
        h, w = grey.shape
        ring = self.is_ring(grey) if self.ring is None else self.ring
        center = self.ring_center or ((w - 1) / 2.0, (h - 1) / 2.0)
        valid = None
        if ring:
            valid = grey > 2  # the black outside and the inner hole carry no heat reading
            if not valid.any():
                valid = None
        mask, thr = self.hot_mask(grey, valid)
        self.last_threshold = thr
        n, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
        min_area = self.min_area * h * w if self.min_area < 1 else self.min_area
        out = []
        for labels_of, (x, y, bw, bh), area in self._groups(stats, n, min_area, ring):
            if area < min_area:
                continue
            crop = labels[y:y + bh, x:x + bw]
            blob = crop == labels_of[0] if len(labels_of) == 1 else np.isin(crop, labels_of)
            mean = float(grey[y:y + bh, x:x + bw][blob].mean())
            if ring:
                ratio, cut_h, cut_w = self._radial_ratio(blob, x, y, center), False, False
            else:
                ratio, cut_h, cut_w = bh / float(bw), y <= 0 or y + bh >= h, x <= 0 or x + bw >= w
            out.append(Blob((x, y, bw, bh), area, area / float(bw * bh), mean, self.temp_of(mean), ratio, ring,
                            cut_h, cut_w, thr, area / float(h * w)))
        return out

    def judge(self, blob: Blob) -> tuple[float | None, str]:
        """(score, "") for a blob taken as a person; (None, the reason) for one refused."""
        max_area = self.max_area * blob.area / blob.frame_fraction if self.max_area < 1 else self.max_area
        if blob.area > max_area:
            return None, f"area {blob.area} px > max_area"
        if not self.fill_range[0] <= blob.fill <= self.fill_range[1]:
            return None, f"fill {blob.fill:.2f} outside fill_range {self.fill_range}"
        if self.temp_range_c is not None and not self.temp_range_c[0] <= blob.temp_c <= self.temp_range_c[1]:
            return None, f"mean {blob.temp_c:.1f} C outside temp_range_c {self.temp_range_c}"
        lo, hi = self.ring_aspect_range if blob.ring else self.aspect_range
        ratio = blob.ratio
        if blob.cut_h and blob.cut_w:
            ok = True
        elif blob.cut_h:  # cut at the top or bottom: it was taller than it looks
            ok = ratio <= hi
        elif blob.cut_w:
            ok = ratio >= lo
        else:
            ok = lo <= ratio <= hi
        if not ok:
            which = "ring_aspect_range" if blob.ring else "aspect_range"
            return None, f"height/width {ratio:.2f} outside {which} ({lo}, {hi})"
        heat = float(np.clip((blob.mean_grey - blob.threshold) / 40.0 + 0.5, 0.0, 1.0))
        mid, half = (lo + hi) / 2, max((hi - lo) / 2, 1e-6)
        shape = float(np.clip(1.0 - 0.5 * abs(min(max(ratio, lo), hi) - mid) / half, 0.0, 1.0))
        score = 0.3 + 0.7 * (0.5 * heat + 0.5 * shape)
        if score < self.conf_threshold:
            return None, f"score {score:.2f} < conf_threshold"
        return score, ""

    def detect(self, image: np.ndarray) -> list[Detection]:
        """People in a thermal frame (grey HxW; a BGR frame is converted to grey), best score first."""
        t0 = time.perf_counter()
        blobs = self.candidates(image)
        t1 = time.perf_counter()
        dets = []
        for b in blobs:
            score, _ = self.judge(b)
            if score is not None:
                dets.append(Detection(tuple(float(v) for v in b.box), score, 0, "person"))
        dets.sort(key=lambda d: -d.score)
        dets = dets[: self.max_detections]
        t2 = time.perf_counter()
        self.last_timings_ms = {"preprocess": 0.0, "inference": (t1 - t0) * 1e3, "postprocess": (t2 - t1) * 1e3}
        return dets

    def _groups(self, stats: np.ndarray, n: int, min_area: float, ring: bool
                ) -> list[tuple[list[int], tuple[int, int, int, int], int]]:
        """Components, with a small one just above a larger one merged into it (a head over a body).

        Largest first; a component under half a group's area, centred over the group's width, whose
        bottom lies at most ``merge_gap`` x the group's height above the group's top joins it. Not
        done in ring images, where "above" is along the radius.
        """
        order = [i for i in range(1, n) if stats[i, 4] >= 0.1 * min_area]
        order.sort(key=lambda i: -int(stats[i, 4]))
        groups: list[list] = []  # [labels, x1, y1, x2, y2, area]
        for i in order:
            x, y, bw, bh, area = (int(v) for v in stats[i])
            cx = x + bw / 2
            for g in groups:
                if ring or self.merge_gap <= 0 or area >= 0.5 * g[5]:
                    continue
                gap = g[2] - (y + bh)
                if g[1] <= cx <= g[3] and -0.5 * bh <= gap <= self.merge_gap * (g[4] - g[2]):
                    g[0].append(i)
                    g[1], g[2] = min(g[1], x), min(g[2], y)
                    g[3], g[4] = max(g[3], x + bw), max(g[4], y + bh)
                    g[5] += area
                    break
            else:
                groups.append([[i], x, y, x + bw, y + bh, area])
        return [(g[0], (g[1], g[2], g[3] - g[1], g[4] - g[2]), g[5]) for g in groups]

    @staticmethod
    def _radial_ratio(blob: np.ndarray, x0: int, y0: int, center: tuple[float, float]) -> float:
        """Extent along the ring's radius over the arc length across it, for a blob in a ring image."""
        ys, xs = np.nonzero(blob)
        dx = xs + x0 - center[0]
        dy = ys + y0 - center[1]
        rho = np.hypot(dx, dy)
        phi = np.arctan2(dy, dx)
        mean_phi = math.atan2(float(np.sin(phi).mean()), float(np.cos(phi).mean()))
        dphi = np.angle(np.exp(1j * (phi - mean_phi)))
        radial = float(rho.max() - rho.min()) + 1.0
        across = float((dphi.max() - dphi.min()) * np.median(rho)) + 1.0
        return radial / across
