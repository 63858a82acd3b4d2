"""A cascade of boosted MB-LBP classifiers, trained with numpy and written as OpenCV cascade XML.

This is what ``opencv_traincascade -featureType LBP -bt GAB -maxDepth 1`` does (Viola and Jones's
attentional cascade; Liao et al.'s multi-block LBP features; the Haider thesis's object detector),
for machines without that tool: OpenCV 4 dropped ``opencv_traincascade`` and
``opencv_createsamples`` from its apps, so Debian 12's ``libopencv-dev`` (OpenCV 4.6) does not ship
them. The XML it writes is read by ``cv2.CascadeClassifier`` like the tool's.

- Features: every 3x3 grid of equal blocks of ``w`` x ``h`` pixels that fits the window; the code
  is 8 bits, one per outer block, set when that block's sum is at least the centre block's
  (OpenCV's bit order: clockwise from the top-left block, top-left = bit 7).
- Weak classifiers: categorical stumps on one feature's 256 codes, fitted by Gentle AdaBoost
  (weighted least squares of y in {-1, +1}); the best subset of codes for a two-leaf regression is
  a prefix of the codes sorted by their mean response (Breiman), so one sort per feature finds it.
  Samples carrying the lightest ``1 - weight_trim`` of the weight are left out of each fit.
- Stages: weak classifiers are added until, with the threshold that keeps ``min_hit_rate`` of the
  stage's positives, at most ``max_false_alarm`` of its negatives pass (or ``max_weak`` is reached).
- Each stage trains on positives the cascade so far accepts and on negatives it wrongly accepts
  (hard negatives), as the tool does.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import cv2
import numpy as np

CATEGORIES = 256
# (column, row) of each outer block in the 3x3 grid -> its bit in the code (cv2's LBPEvaluator order)
BIT_OF_BLOCK = {(0, 0): 128, (1, 0): 64, (2, 0): 32, (2, 1): 16, (2, 2): 8, (1, 2): 4, (0, 2): 2, (0, 1): 1}


def feature_rects(width: int, height: int) -> np.ndarray:
    """Every MB-LBP feature of a ``width`` x ``height`` window as (x, y, block w, block h), grouped by block size."""
    rects = []
    for bw in range(1, width // 3 + 1):
        for bh in range(1, height // 3 + 1):
            ys, xs = np.mgrid[0:height - 3 * bh + 1, 0:width - 3 * bw + 1]
            n = xs.size
            rects.append(np.stack([xs.ravel(), ys.ravel(), np.full(n, bw), np.full(n, bh)], 1))
    return np.concatenate(rects).astype(np.int32)


def integrals(samples: np.ndarray) -> np.ndarray:
    """(N, H, W) uint8 -> (N, H + 1, W + 1) int32 integral images (a zero row and column first)."""
    s = np.asarray(samples)
    ii = np.zeros((s.shape[0], s.shape[1] + 1, s.shape[2] + 1), np.int32)
    np.cumsum(np.cumsum(s, axis=1, dtype=np.int32), axis=2, out=ii[:, 1:, 1:])
    return ii


def all_codes(samples: np.ndarray) -> np.ndarray:
    """LBP codes of every feature of :func:`feature_rects` for each sample: (F, N) uint8, features first."""
    s = np.asarray(samples)
    n, height, width = s.shape
    ii = integrals(s)
    out = []
    for bw in range(1, width // 3 + 1):
        for bh in range(1, height // 3 + 1):
            # block sums of every bw x bh block at every top-left corner: (N, H + 1 - bh, W + 1 - bw)
            blocks = (ii[:, bh:, bw:] - ii[:, :-bh, bw:] - ii[:, bh:, :-bw] + ii[:, :-bh, :-bw])
            ny, nx = height - 3 * bh + 1, width - 3 * bw + 1

            def block(col: int, row: int, blocks=blocks, ny=ny, nx=nx, bw=bw, bh=bh) -> np.ndarray:
                return blocks[:, row * bh:row * bh + ny, col * bw:col * bw + nx]

            centre = block(1, 1)
            code = np.zeros((n, ny, nx), np.uint8)
            for (col, row), bit in BIT_OF_BLOCK.items():
                code |= np.where(block(col, row) >= centre, np.uint8(bit), np.uint8(0))
            out.append(code.reshape(n, -1).T)
    return np.ascontiguousarray(np.concatenate(out, axis=0))


def codes_of(ii: np.ndarray, rects: np.ndarray) -> np.ndarray:
    """LBP codes of the features ``rects`` (K, 4) on integral images ``ii``: (N, K) uint8."""
    rects = np.asarray(rects, np.int64).reshape(-1, 4)
    k = np.arange(4)
    px = rects[:, 0, None] + k[None, :] * rects[:, 2, None]  # (K, 4) grid x
    py = rects[:, 1, None] + k[None, :] * rects[:, 3, None]
    pts = ii[:, py[:, :, None], px[:, None, :]].astype(np.int64)  # (N, K, 4 rows, 4 cols)
    blocks = pts[:, :, 1:, 1:] - pts[:, :, :-1, 1:] - pts[:, :, 1:, :-1] + pts[:, :, :-1, :-1]  # (N, K, 3, 3)
    centre = blocks[:, :, 1, 1]
    code = np.zeros(blocks.shape[:2], np.uint8)
    for (col, row), bit in BIT_OF_BLOCK.items():
        code |= np.where(blocks[:, :, row, col] >= centre, np.uint8(bit), np.uint8(0))
    return code


# -- boosting ---------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Stump:
    """A categorical stump: codes in ``left`` (a 256-bool mask) give ``left_value``, the others ``right_value``."""

    feature: int  # index into the feature table
    left: np.ndarray  # (256,) bool
    left_value: float
    right_value: float

    def predict(self, codes: np.ndarray) -> np.ndarray:
        return np.where(self.left[codes], np.float32(self.left_value), np.float32(self.right_value))


def best_split(w_hist: np.ndarray, s_hist: np.ndarray) -> tuple[int, np.ndarray, float, float, float]:
    """Gentle AdaBoost's best categorical split over features.

    ``w_hist[f, c]``: the weight of the samples with code ``c`` on feature ``f``; ``s_hist``: the same
    weighted by the label y in {-1, +1}. Returns (feature, left mask, left value, right value, gain),
    where the gain ``SL^2 / WL + SR^2 / WR`` is what a split removes from the weighted squared error.
    """
    eps = 1e-12
    w_hist = np.asarray(w_hist, np.float64)
    s_hist = np.asarray(s_hist, np.float64)
    mean = np.where(w_hist > 0, s_hist / np.maximum(w_hist, eps), 0.0)
    order = np.argsort(mean, axis=1, kind="stable")
    ws = np.take_along_axis(w_hist, order, 1)
    ss = np.take_along_axis(s_hist, order, 1)
    wl, sl = np.cumsum(ws, 1)[:, :-1], np.cumsum(ss, 1)[:, :-1]
    wt, st = w_hist.sum(1, keepdims=True), s_hist.sum(1, keepdims=True)
    wr, sr = wt - wl, st - sl
    gain = np.where((wl > eps) & (wr > eps), sl ** 2 / np.maximum(wl, eps) + sr ** 2 / np.maximum(wr, eps), -1.0)
    flat = int(np.argmax(gain))
    f, cut = divmod(flat, gain.shape[1])
    left = np.zeros(CATEGORIES, bool)
    left[order[f, :cut + 1]] = True
    left_value = float(sl[f, cut] / wl[f, cut])
    right_value = float(sr[f, cut] / wr[f, cut])
    return f, left, left_value, right_value, float(gain[f, cut])


def fit_stump(codes: np.ndarray, y: np.ndarray, weights: np.ndarray, weight_trim: float = 0.95) -> Stump:
    """The Gentle AdaBoost stump for ``codes`` (F, N) uint8, labels ``y`` (N,) in {-1, +1} and ``weights``."""
    w = np.asarray(weights, np.float64)
    keep = np.arange(len(w))
    if weight_trim < 1.0:  # drop the lightest samples that together carry 1 - weight_trim of the weight
        order = np.argsort(-w, kind="stable")
        cum = np.cumsum(w[order])
        n_keep = int(np.searchsorted(cum, weight_trim * cum[-1])) + 1
        keep = np.sort(order[:max(n_keep, min(len(w), 2))])
    sub = codes[:, keep] if len(keep) < len(w) else codes
    wk = w[keep]
    shift = np.where(y[keep] > 0, CATEGORIES, 0).astype(np.int32)  # positives' codes counted in bins 256..511
    n_feat = sub.shape[0]
    hist = np.empty((n_feat, 2 * CATEGORIES))
    for f in range(n_feat):
        hist[f] = np.bincount(sub[f] + shift, weights=wk, minlength=2 * CATEGORIES)
    neg_w, pos_w = hist[:, :CATEGORIES], hist[:, CATEGORIES:]
    f, left, lv, rv, _ = best_split(pos_w + neg_w, pos_w - neg_w)
    return Stump(f, left, float(np.float32(lv)), float(np.float32(rv)))


@dataclass
class Stage:
    stumps: list[Stump] = field(default_factory=list)
    threshold: float = 0.0

    def sums(self, codes_by_stump: np.ndarray) -> np.ndarray:
        """Stage sums for codes (N, len(stumps)), one column per stump (added in float32 like cv2)."""
        total = np.zeros(codes_by_stump.shape[0], np.float32)
        for k, s in enumerate(self.stumps):
            total += s.predict(codes_by_stump[:, k])
        return total


@dataclass
class StageReport:
    weak: int
    hit_rate: float
    false_alarm: float


def train_stage(codes: np.ndarray, y: np.ndarray, min_hit_rate: float, max_false_alarm: float,
                max_weak: int = 100, weight_trim: float = 0.95, on_weak=None) -> tuple[Stage, StageReport]:
    """Boost stumps on ``codes`` (F, N) until the stage meets ``max_false_alarm`` at ``min_hit_rate``."""
    y = np.where(np.asarray(y) > 0, 1.0, -1.0)
    pos, neg = y > 0, y < 0
    n_pos = int(pos.sum())
    if n_pos == 0 or not neg.any():
        raise ValueError("a stage needs positives and negatives")
    w = np.where(pos, 0.5 / n_pos, 0.5 / int(neg.sum()))
    stage = Stage()
    total = np.zeros(len(y), np.float32)
    hit = fa = 1.0
    while len(stage.stumps) < max_weak:
        stump = fit_stump(codes, y, w, weight_trim)
        out = stump.predict(codes[stump.feature])
        total += out
        stage.stumps.append(stump)
        w = w * np.exp(-y * out)
        w /= w.sum()
        ps = np.sort(total[pos])
        thr = float(ps[min(int((1.0 - min_hit_rate) * n_pos), n_pos - 1)])
        hit = float((total[pos] >= thr).mean())
        fa = float((total[neg] >= thr).mean())
        stage.threshold = thr
        if on_weak is not None:
            on_weak(len(stage.stumps), hit, fa)
        if fa <= max_false_alarm:
            break
    # a margin below the lowest kept positive, so float rounding in cv2 cannot flip it
    stage.threshold = float(np.float32(stage.threshold - 1e-4 * max(1.0, abs(stage.threshold))))
    return stage, StageReport(len(stage.stumps), hit, fa)


# -- the cascade --------------------------------------------------------------------------------------------------
@dataclass
class Cascade:
    width: int
    height: int
    rects: np.ndarray  # (F, 4) the feature table the stumps index
    stages: list[Stage] = field(default_factory=list)
    params: dict = field(default_factory=dict)

    @classmethod
    def from_xml(cls, path: str) -> Cascade:
        """An LBP cascade XML of this format (written here or by opencv_traincascade) back as stages, to go on."""
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
        try:
            node = fs.getNode("cascade")
            if node.empty() or node.getNode("featureType").string() != "LBP":
                raise ValueError(f"{path} is not a new-format LBP cascade")
            w, h = int(node.getNode("width").real()), int(node.getNode("height").real())
            table = feature_rects(w, h)
            index = {tuple(int(v) for v in r): i for i, r in enumerate(table)}
            feats = node.getNode("features")
            rects = []
            for i in range(feats.size()):
                r = feats.at(i).getNode("rect")
                rects.append(tuple(int(r.at(k).real()) for k in range(4)))
            stages_node = node.getNode("stages")
            stages = []
            for i in range(stages_node.size()):
                sn = stages_node.at(i)
                weak = sn.getNode("weakClassifiers")
                stumps = []
                for j in range(weak.size()):
                    nodes = weak.at(j).getNode("internalNodes")
                    leaves = weak.at(j).getNode("leafValues")
                    vals = [int(nodes.at(k).real()) for k in range(nodes.size())]
                    if len(vals) != 11:
                        raise ValueError(f"{path}: only stumps (depth 1) can be read back (stage {i}, weak {j})")
                    words = np.array(vals[3:], np.int64) & 0xFFFFFFFF
                    left = np.array([(words[c >> 5] >> (c & 31)) & 1 for c in range(CATEGORIES)], bool)
                    stumps.append(Stump(index[rects[vals[2]]], left, leaves.at(0).real(), leaves.at(1).real()))
                stages.append(Stage(stumps, float(sn.getNode("stageThreshold").real())))
        finally:
            fs.release()
        return cls(w, h, table, stages)

    def used_features(self) -> list[int]:
        return sorted({s.feature for st in self.stages for s in st.stumps})

    def accept(self, ii: np.ndarray, stages: int | None = None) -> np.ndarray:
        """Which windows (integral images, (N, H + 1, W + 1)) pass the first ``stages`` stages."""
        alive = np.ones(ii.shape[0], bool)
        for st in self.stages[:stages]:
            idx = np.nonzero(alive)[0]
            if not len(idx):
                break
            feats = np.array([s.feature for s in st.stumps])
            codes = codes_of(ii[idx], self.rects[feats])
            alive[idx[st.sums(codes) < np.float32(st.threshold)]] = False
        return alive

    def last_sum(self, ii: np.ndarray) -> np.ndarray:
        """The last stage's sum per window (what cv2 reports as levelWeights for accepted windows)."""
        st = self.stages[-1]
        return st.sums(codes_of(ii, self.rects[np.array([s.feature for s in st.stumps])]))

    def to_xml(self, comment: str = "") -> str:
        """OpenCV's cascade XML (the format opencv_traincascade writes), with only the used features."""
        used = self.used_features()
        remap = {f: i for i, f in enumerate(used)}
        p = self.params
        out = ['<?xml version="1.0"?>']
        if comment:
            out.append("<!--\n" + comment.replace("--", "- -").rstrip() + "\n-->")
        out += ["<opencv_storage>", "<cascade>", "  <stageType>BOOST</stageType>", "  <featureType>LBP</featureType>",
                f"  <height>{self.height}</height>", f"  <width>{self.width}</width>", "  <stageParams>",
                "    <boostType>GAB</boostType>",
                f"    <minHitRate>{p.get('min_hit_rate', 0.995):.9g}</minHitRate>",
                f"    <maxFalseAlarm>{p.get('max_false_alarm', 0.5):.9g}</maxFalseAlarm>",
                f"    <weightTrimRate>{p.get('weight_trim', 0.95):.9g}</weightTrimRate>",
                "    <maxDepth>1</maxDepth>",
                f"    <maxWeakCount>{p.get('max_weak', 100)}</maxWeakCount></stageParams>",
                "  <featureParams>", f"    <maxCatCount>{CATEGORIES}</maxCatCount>",
                "    <featSize>1</featSize></featureParams>", f"  <stageNum>{len(self.stages)}</stageNum>",
                "  <stages>"]
        for i, st in enumerate(self.stages):
            out += [f"    <!-- stage {i} -->", "    <_>", f"      <maxWeakCount>{len(st.stumps)}</maxWeakCount>",
                    f"      <stageThreshold>{st.threshold:.9g}</stageThreshold>", "      <weakClassifiers>"]
            for s in st.stumps:
                ints = subset_words(s.left)
                out += ["        <_>", "          <internalNodes>",
                        f"            0 -1 {remap[s.feature]} " + " ".join(str(int(v)) for v in ints)
                        + "</internalNodes>",
                        "          <leafValues>",
                        f"            {s.left_value:.9g} {s.right_value:.9g}</leafValues></_>"]
            out.append("      </weakClassifiers></_>")
        out += ["  </stages>", "  <features>"]
        for f in used:
            x, y, w, h = (int(v) for v in self.rects[f])
            out += ["    <_>", "      <rect>", f"        {x} {y} {w} {h}</rect></_>"]
        out += ["  </features>", "</cascade>", "</opencv_storage>", ""]
        return "\n".join(out)


def subset_words(left: np.ndarray) -> np.ndarray:
    """A 256-bool code mask as cv2's 8 int32 words: code c is bit ``c & 31`` of word ``c >> 5``."""
    bits = np.asarray(left, bool).reshape(8, 32).astype(np.uint64) << np.arange(32, dtype=np.uint64)
    return bits.sum(1).astype(np.uint32).view(np.int32)


def load_check(path: str) -> cv2.CascadeClassifier:
    """The XML at ``path`` as a cv2.CascadeClassifier; ValueError when cv2 cannot read it."""
    try:
        clf = cv2.CascadeClassifier(str(path))
    except cv2.error as exc:
        raise ValueError(f"cv2 cannot read the cascade {path}: {exc}") from None
    if clf.empty():
        raise ValueError(f"cv2 read no cascade from {path}")
    return clf


def window_count(image_hw: Sequence[int], window: tuple[int, int], scale_factor: float) -> int:
    """About how many windows cv2's detectMultiScale tests in an image (step 2 px until scale 2, then 1)."""
    h, w = image_hw
    total, factor = 0, 1.0
    while window[0] * factor <= w and window[1] * factor <= h:
        sw, sh = int(round(w / factor)), int(round(h / factor))
        step = 1 if factor > 2 else 2
        nx, ny = sw - window[0] + 1, sh - window[1] + 1
        if nx > 0 and ny > 0:
            total += ((nx + step - 1) // step) * ((ny + step - 1) // step)
        factor *= scale_factor
    return total
