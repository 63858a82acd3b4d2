"""Is the tracker still on the target? Luo et al., section 2.3 and Algorithm 1, plus an appearance model.

The paper checks every tracked box against the last accepted one with two criteria: the
intersection over union of the two boxes (eq. 6; a tracker that jumps to another object moves
far in one frame) and the Hamming distance between the perceptual hashes (pHash) of the two
patches (a tracker that drifted onto the background or onto another object sees other content).
A check that passes moves the reference to the current frame ("hash_prev = hash_cur"); a check
that fails keeps it, and after ``fail_limit`` failed checks in a row the track is declared wrong so
that the caller re-initialises the tracker from a detection (:class:`TrackVerifier`).

pHash and IoU say "the tracker is no longer where it was"; they cannot say "this detection is our
target and not a bystander of the same class". :class:`AppearanceModel` does that: a hue-saturation
histogram of the inner part of the box (the target's colours, little background) plus a slowly
averaged pHash, learnt at the first lock. A detection that disagrees with the track replaces it
only when it matches the target's appearance.

Defaults, measured on simulator frames (640x480, 15 Hz; a robot 64-70 px wide crossing 2 m away,
two robots with obstacles behind, two people 40-70 x 180-270 px walking past each other):

* Hamming distance of the 64-bit pHashes. The same target in consecutive frames: truth boxes
  median 5, 95th percentile 11, 99th 14, worst 18 (n=179); KCF boxes median 5, 95th 13, 99th 19,
  worst 21 (n=84; the worst is a walking person while another passes behind). The same patch
  shifted 1 / 2 / 4 px: means 6 / 8 / 14 bits (the boxes are small and edged by the background,
  so pHash is sensitive to alignment). Target against the background (same-size boxes beside it or
  anywhere off the actors): 1st percentile 11, 5th 15, median 29 (n=1235); beside a robot 21-37,
  beside a person 12-29. Target against a bystander: median 25 (robot vs robot 23-37). Running this
  verifier on five KCF tracks (39 frames each): ``hamming_max`` 14 or 16 declared two good tracks
  wrong; 18 (with ``fail_limit = 2``) declared none wrong and flagged every real loss within two
  checks. Jumps are caught by the IoU anyway; the appearance model, not pHash, separates people.
* IoU of consecutive boxes: truth min 0.68, median 0.85; KCF min 0.74, median 0.84. A jump to
  another object or beside the target gives 0. ``iou_min = 0.35`` catches a jump of more than about
  half the box width ((w - d) / (w + d) < 0.35) and leaves room for faster targets, for
  ``period`` > 1 (the reference is the last checked box) and for a size correction by ``reinit``.
* ``fail_limit = 2``: one odd frame is forgiven (it happened once on a good track at 18 bits), two
  in a row are not: at 15 Hz a wrong track is reported within about 130 ms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from perception.frames import Box

HASH_BITS = 64

_hasher = cv2.img_hash.PHash_create()


# -- the two criteria ------------------------------------------------------------------------------------------
def iou(a: Box, b: Box) -> float:
    """Intersection over union of two (x, y, w, h) boxes (Luo eq. 6), in [0, 1]; 0 when either is empty."""
    ax, ay, aw, ah = (float(v) for v in a)
    bx, by, bw, bh = (float(v) for v in b)
    if aw <= 0 or ah <= 0 or bw <= 0 or bh <= 0:
        return 0.0
    iw = min(ax + aw, bx + bw) - max(ax, bx)
    ih = min(ay + ah, by + bh) - max(ay, by)
    if iw <= 0 or ih <= 0:
        return 0.0
    inter = iw * ih
    return min(1.0, inter / (aw * ah + bw * bh - inter))


def _check_image(frame: object, who: str) -> np.ndarray:
    if not isinstance(frame, np.ndarray) or frame.dtype != np.uint8:
        kind = frame.dtype if isinstance(frame, np.ndarray) else type(frame).__name__
        raise ValueError(f"{who}: frame must be a uint8 numpy array (BGR or grey), got {kind}")
    if frame.ndim == 3 and frame.shape[2] == 1:
        frame = frame[:, :, 0]
    if not (frame.ndim == 2 or (frame.ndim == 3 and frame.shape[2] == 3)):
        raise ValueError(f"{who}: frame must be HxW (grey) or HxWx3 (BGR), got shape {frame.shape}")
    return frame


def crop(frame: np.ndarray, box: Box | None, inner: float = 1.0) -> np.ndarray | None:
    """The pixels of ``box`` (its centred ``inner`` fraction of width and height) clipped to the frame.

    None when nothing is left (no box, an empty box, a box outside the frame).
    """
    if box is None:
        return None
    x, y, w, h = (float(v) for v in box)
    if not all(math.isfinite(v) for v in (x, y, w, h)) or w <= 0 or h <= 0:
        return None
    x, y = x + w * (1 - inner) / 2, y + h * (1 - inner) / 2
    w, h = w * inner, h * inner
    height, width = frame.shape[:2]
    x0, y0 = max(0, math.floor(x)), max(0, math.floor(y))
    x1, y1 = min(width, math.ceil(x + w)), min(height, math.ceil(y + h))
    if x1 - x0 < 1 or y1 - y0 < 1:
        return None
    return frame[y0:y1, x0:x1]


def phash(frame: np.ndarray, box: Box | None) -> np.ndarray | None:
    """64-bit perceptual hash (a (1, 8) uint8 array) of the patch under ``box``, clipped to the frame.

    None for an empty patch. OpenCV's PHash: grey, 32x32, DCT, the 8x8 lowest frequencies against their mean.
    """
    patch = crop(_check_image(frame, "phash"), box)
    if patch is None:
        return None
    return _hasher.compute(np.ascontiguousarray(patch))


def _check_hash(h: object, who: str) -> np.ndarray:
    if not isinstance(h, np.ndarray) or h.dtype != np.uint8 or h.size != HASH_BITS // 8:
        raise ValueError(f"{who}: a hash must be a uint8 array of {HASH_BITS // 8} bytes (from phash()), got {h!r}")
    return h.reshape(1, -1)


def hamming(a: np.ndarray, b: np.ndarray) -> int:
    """Number of differing bits between two pHashes, 0..64."""
    return int(_hasher.compare(_check_hash(a, "hamming"), _check_hash(b, "hamming")))


# -- Algorithm 1: checking the track ---------------------------------------------------------------------------
@dataclass(frozen=True)
class VerifierConfig:
    """Limits of a good track (see the module docs for the measurements behind the defaults)."""

    hamming_max: int = 18  # a check fails when the pHash distance to the reference exceeds this (bits, 0..64)
    iou_min: float = 0.35  # ... or when the IoU with the reference box falls below this
    fail_limit: int = 2  # failed checks in a row before the track is declared wrong
    period: int = 1  # check every N-th frame after reset (1: every frame)

    def __post_init__(self) -> None:
        def need(ok: bool, field: str, what: str) -> None:
            if not ok:
                raise ValueError(f"VerifierConfig.{field} must be {what}, got {getattr(self, field)!r}")

        def is_int(v: object) -> bool:
            return isinstance(v, int | np.integer) and not isinstance(v, bool)

        need(is_int(self.hamming_max) and 0 <= self.hamming_max <= HASH_BITS, "hamming_max",
             f"an integer in [0, {HASH_BITS}]")
        need(isinstance(self.iou_min, int | float) and not isinstance(self.iou_min, bool)
             and 0.0 <= self.iou_min <= 1.0, "iou_min", "a number in [0, 1]")
        need(is_int(self.fail_limit) and self.fail_limit >= 1, "fail_limit", "an integer >= 1")
        need(is_int(self.period) and self.period >= 1, "period", "an integer >= 1")


@dataclass(frozen=True)
class VerificationResult:
    checked: bool  # False when this frame was skipped by ``period``
    ok: bool  # this check passed (skipped frames: the last check's outcome)
    hamming: int | None  # pHash distance to the reference, None when not computed
    iou: float | None  # IoU with the reference box, None when not computed
    consecutive_fails: int
    track_wrong: bool  # consecutive_fails reached fail_limit: re-initialise from a detection
    reason: str  # "ok", "hamming 31 > 18", "iou 0.12 < 0.35", "no box", "empty patch", "skipped (period 3)"


class TrackVerifier:
    """Algorithm 1's check: every ``period`` frames compare the tracked patch with the last accepted one.

    ``reset(frame, box)`` takes a box as the reference (first lock, or a re-initialisation from a
    detection) and clears the fail count. ``check(frame, box)`` with the tracker's box (None when the
    tracker lost it, which fails the check) returns a :class:`VerificationResult`. A check that passes
    moves the reference (hash and box) to this frame; a failed one leaves it, so a track that stays
    on the wrong thing keeps failing.
    """

    def __init__(self, config: VerifierConfig | None = None) -> None:
        self.config = config or VerifierConfig()
        self.ref_hash: np.ndarray | None = None
        self.ref_box: Box | None = None
        self.consecutive_fails = 0
        self._frames = 0  # frames since reset

    @property
    def ready(self) -> bool:
        return self.ref_hash is not None

    @property
    def frames_since_reset(self) -> int:
        """Checks since the last ``reset``: 0 right after a new lock."""
        return self._frames

    def reset(self, frame: np.ndarray, box: Box) -> None:
        h = phash(frame, box)
        if h is None:
            raise ValueError(f"TrackVerifier.reset: box {box!r} has no pixels inside the "
                             f"{frame.shape[1]}x{frame.shape[0]} frame")
        self.ref_hash, self.ref_box = h, tuple(float(v) for v in box)  # type: ignore[assignment]
        self.consecutive_fails, self._frames = 0, 0

    def check(self, frame: np.ndarray, box: Box | None) -> VerificationResult:
        if self.ref_hash is None or self.ref_box is None:
            raise RuntimeError("TrackVerifier.check() before reset(frame, box)")
        cfg = self.config
        self._frames += 1
        if self._frames % cfg.period:
            return VerificationResult(False, self.consecutive_fails == 0, None, None, self.consecutive_fails,
                                      self.consecutive_fails >= cfg.fail_limit, f"skipped (period {cfg.period})")
        dist: int | None = None
        overlap: float | None = None
        if box is None:
            problems = ["no box"]
        else:
            h = phash(frame, box)
            overlap = iou(box, self.ref_box)
            if h is None:
                problems = ["empty patch"]
            else:
                dist = hamming(h, self.ref_hash)
                problems = []
                if dist > cfg.hamming_max:
                    problems.append(f"hamming {dist} > {cfg.hamming_max}")
            if overlap < cfg.iou_min:
                problems.append(f"iou {overlap:.2f} < {cfg.iou_min:.2f}")
        if problems:
            self.consecutive_fails += 1
        else:
            self.ref_hash, self.ref_box = h, tuple(float(v) for v in box)  # type: ignore[union-attr, assignment]
            self.consecutive_fails = 0
        return VerificationResult(True, not problems, dist, overlap, self.consecutive_fails,
                                  self.consecutive_fails >= cfg.fail_limit, "; ".join(problems) or "ok")


# -- what makes this target different from a bystander --------------------------------------------------------
class AppearanceModel:
    """The target's look: a hue-saturation histogram of the inner part of its box plus a running pHash.

    ``learn(frame, box)`` sets the model at the first lock and afterwards blends the new look in
    with weight ``rate`` (slow, so that a few frames on a bystander do not become the target).
    ``similarity(frame, box)`` in [0, 1] is ``hist_weight`` x (1 - Bhattacharyya distance of the
    histograms) + (1 - hist_weight) x (1 - Hamming / 32, floored at 0; 32 bits is what unrelated
    patches give); ``matches`` compares it with ``threshold``.

    Measured on simulator frames (learnt on the first frame, updated on every later one): two people
    in red and blue shirts, the target scores 0.57-0.92 and the bystander 0.07-0.31; two robots of
    the same kind (red and grey), 0.57-0.82 against 0.13-0.33. On real footage (the real check set's tuning
    split: frame pairs of one person in a shot, and of different people) the same person scores 0.43 or more
    on 95 % of pairs (median 0.77) and other people at most 0.26, so real colours are less saturated and a
    real person's look varies more. ``threshold = 0.4`` sits between both.
    The pHash part alone hardly separates two people (0.56 against 0.62), so it weighs 0.2.

    A box the frame cuts off at the top or bottom (a person nearer than fits in view) is compared as the whole
    body's box behind it (:meth:`body_box`, from the learnt height-to-width ratio), so that the histogram covers
    the same part of the body as the one learnt. In the simulator's walking family (seed 13, ten scenarios) the
    true target's cut-off detections scored under the threshold on 229 of 336 frames without it.
    """

    def __init__(self, rate: float = 0.05, threshold: float = 0.4, inner: float = 0.6,
                 hue_bins: int = 30, sat_bins: int = 32, hist_weight: float = 0.8) -> None:
        for field, v, lo, lo_open in (("rate", rate, 0.0, False), ("threshold", threshold, 0.0, False),
                                      ("inner", inner, 0.0, True), ("hist_weight", hist_weight, 0.0, False)):
            if isinstance(v, bool) or not isinstance(v, int | float) or not (lo < v <= 1 if lo_open else lo <= v <= 1):
                raise ValueError(f"AppearanceModel.{field} must be a number in {'(0' if lo_open else '[0'}, 1], "
                                 f"got {v!r}")
        for field, v in (("hue_bins", hue_bins), ("sat_bins", sat_bins)):
            if isinstance(v, bool) or not isinstance(v, int) or not 2 <= v <= 256:
                raise ValueError(f"AppearanceModel.{field} must be an integer in [2, 256], got {v!r}")
        self.rate, self.threshold, self.inner = float(rate), float(threshold), float(inner)
        self.hue_bins, self.sat_bins, self.hist_weight = hue_bins, sat_bins, float(hist_weight)
        self.hist: np.ndarray | None = None  # hue x sat, sums to 1
        self.bit_mean: np.ndarray | None = None  # running mean of the 64 hash bits
        self.aspect: float | None = None  # height / width of the whole target's box (rate-weighted)
        self.n_learnt = 0

    @property
    def learnt(self) -> bool:
        return self.hist is not None

    @staticmethod
    def _cut(frame: np.ndarray, box: Box) -> tuple[bool, bool]:
        """Is the box cut off by the top, the bottom of the frame?"""
        return float(box[1]) <= 1.0, float(box[1]) + float(box[3]) >= frame.shape[0] - 1.0

    def body_box(self, frame: np.ndarray, box: Box | None) -> Box | None:
        """The whole target's box behind a box the frame cuts off at the top or bottom, from the width and the
        learnt height-to-width ratio: a target nearer than fits in view shows its middle only, and the inner part
        of the cut box is then another part of the body (the legs, not the torso) than the one learnt."""
        if box is None or self.aspect is None:
            return box
        x, y, w, h = (float(v) for v in box)
        top, bottom = self._cut(frame, box)
        full = w * self.aspect
        if not (top or bottom) or not math.isfinite(full) or h >= full:
            return box
        if top and bottom:
            y = y + h / 2.0 - full / 2.0
        elif top:
            y = y + h - full
        return x, y, w, full

    def _hist(self, frame: np.ndarray, box: Box | None) -> np.ndarray | None:
        patch = crop(_check_image(frame, "AppearanceModel"), self.body_box(frame, box), self.inner)
        if patch is None:
            return None
        if patch.ndim == 2:
            patch = cv2.cvtColor(np.ascontiguousarray(patch), cv2.COLOR_GRAY2BGR)
        hsv = cv2.cvtColor(np.ascontiguousarray(patch), cv2.COLOR_BGR2HSV)
        hist = cv2.calcHist([hsv], [0, 1], None, [self.hue_bins, self.sat_bins], [0, 180, 0, 256])
        return hist / max(float(hist.sum()), 1e-12)

    @staticmethod
    def _bits(h: np.ndarray) -> np.ndarray:
        return np.unpackbits(h.reshape(-1)).astype(np.float32)

    @property
    def hash(self) -> np.ndarray | None:
        """The model's pHash: the majority of each bit over what was learnt (rate-weighted)."""
        if self.bit_mean is None:
            return None
        return np.packbits(self.bit_mean >= 0.5).reshape(1, -1)

    def learn(self, frame: np.ndarray, box: Box, rate: float | None = None) -> bool:
        """Learn the target's look under ``box``: set it the first time, blend with ``rate`` afterwards.

        Returns False (and learns nothing) when the box has no pixels in the frame.
        """
        hist, h = self._hist(frame, box), phash(frame, box)
        if hist is None or h is None:
            return False
        r = self.rate if rate is None else float(rate)
        x, w, bh = float(box[0]), float(box[2]), float(box[3])
        sides_cut = x <= 1.0 or x + w >= frame.shape[1] - 1.0  # its width then is not the body's
        if not any(self._cut(frame, box)) and not sides_cut and w > 0.0:
            self.aspect = bh / w if self.aspect is None else (1 - r) * self.aspect + r * bh / w
        if self.hist is None or self.bit_mean is None:
            self.hist, self.bit_mean = hist, self._bits(h)
        else:
            self.hist = (1 - r) * self.hist + r * hist
            self.hist /= max(float(self.hist.sum()), 1e-12)
            self.bit_mean = (1 - r) * self.bit_mean + r * self._bits(h)
        self.n_learnt += 1
        return True

    def similarity(self, frame: np.ndarray, box: Box | None) -> float:
        """How much the patch under ``box`` looks like the target, in [0, 1]; 0 for an empty patch."""
        if self.hist is None:
            raise RuntimeError("AppearanceModel.similarity() before learn(frame, box)")
        hist, h = self._hist(frame, box), phash(frame, box)
        if hist is None or h is None:
            return 0.0
        s_hist = 1.0 - float(cv2.compareHist(self.hist, hist, cv2.HISTCMP_BHATTACHARYYA))
        s_hash = max(0.0, 1.0 - hamming(h, self.hash) / 32.0)  # type: ignore[arg-type]
        s = self.hist_weight * s_hist + (1.0 - self.hist_weight) * s_hash
        return float(min(1.0, max(0.0, s)))

    def matches(self, frame: np.ndarray, box: Box | None) -> bool:
        return self.similarity(frame, box) >= self.threshold
