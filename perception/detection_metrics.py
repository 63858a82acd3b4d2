"""Detection accuracy: COCO-style average precision, and precision/recall at an operating threshold.

AP uses all-point interpolation of the precision envelope (as COCO and ultralytics do, with 101
recall samples); mAP@0.5:0.95 averages AP over IoU thresholds 0.50, 0.55, ..., 0.95. Precision and
recall are reported at the confidence threshold the detector runs at, matching greedily by score
at IoU 0.5, so they describe what the robot actually sees.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

IOU_THRESHOLDS = np.linspace(0.5, 0.95, 10)


@dataclass(frozen=True)
class ImageDetections:
    boxes: np.ndarray  # (N, 4) x1, y1, x2, y2 in pixels
    scores: np.ndarray  # (N,)
    classes: np.ndarray  # (N,) int


@dataclass(frozen=True)
class ImageTruth:
    boxes: np.ndarray  # (M, 4) x1, y1, x2, y2 in pixels
    classes: np.ndarray  # (M,) int


def box_iou(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise IoU of (N, 4) and (M, 4) xyxy boxes -> (N, M)."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    lt = np.maximum(a[:, None, :2], b[None, :, :2])
    rb = np.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = np.prod(np.clip(rb - lt, 0, None), axis=2)
    area_a = np.prod(np.clip(a[:, 2:] - a[:, :2], 0, None), axis=1)
    area_b = np.prod(np.clip(b[:, 2:] - b[:, :2], 0, None), axis=1)
    union = area_a[:, None] + area_b[None, :] - inter
    return np.where(union > 0, inter / np.where(union > 0, union, 1), 0.0)


def box_overlap(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise intersection over the smaller box's area, (N, M): 1 when one box lies inside the other."""
    a = np.asarray(a, dtype=np.float64).reshape(-1, 4)
    b = np.asarray(b, dtype=np.float64).reshape(-1, 4)
    lt = np.maximum(a[:, None, :2], b[None, :, :2])
    rb = np.minimum(a[:, None, 2:], b[None, :, 2:])
    inter = np.prod(np.clip(rb - lt, 0, None), axis=2)
    area_a = np.prod(np.clip(a[:, 2:] - a[:, :2], 0, None), axis=1)
    area_b = np.prod(np.clip(b[:, 2:] - b[:, :2], 0, None), axis=1)
    small = np.minimum(area_a[:, None], area_b[None, :])
    return np.where(small > 0, inter / np.where(small > 0, small, 1), 0.0)


def _match(det: ImageDetections, gt: ImageTruth, cls: int, iou_thr: np.ndarray
           ) -> tuple[np.ndarray, np.ndarray, int]:
    """Greedy matching by descending score; returns scores, true-positive flags (D, T) and the GT count."""
    dm = det.classes == cls
    gm = gt.classes == cls
    scores = det.scores[dm]
    order = np.argsort(-scores, kind="stable")
    scores = scores[order]
    dboxes = det.boxes[dm][order]
    gboxes = gt.boxes[gm]
    tp = np.zeros((len(scores), len(iou_thr)), bool)
    if len(gboxes) and len(scores):
        ious = box_iou(dboxes, gboxes)
        for t, thr in enumerate(iou_thr):
            taken = np.zeros(len(gboxes), bool)
            for i in range(len(scores)):
                cand = np.where(~taken & (ious[i] >= thr), ious[i], -1.0)
                j = int(np.argmax(cand))
                if cand[j] >= 0:
                    taken[j] = True
                    tp[i, t] = True
    return scores, tp, int(gm.sum())


def average_precision(recall: np.ndarray, precision: np.ndarray) -> float:
    """COCO's 101-point AP: mean over recall levels r of the best precision at recall >= r."""
    recall = np.asarray(recall, dtype=np.float64)
    if recall.size == 0:
        return 0.0
    envelope = np.flip(np.maximum.accumulate(np.flip(np.asarray(precision, dtype=np.float64))))
    idx = np.searchsorted(recall, np.linspace(0, 1, 101), side="left")
    sampled = np.where(idx < len(recall), envelope[np.minimum(idx, len(recall) - 1)], 0.0)
    return float(sampled.mean())


def evaluate(dets: list[ImageDetections], truths: list[ImageTruth], class_names: list[str] | tuple[str, ...],
             conf_threshold: float = 0.25) -> dict:
    """mAP@0.5, mAP@0.5:0.95, precision and recall at ``conf_threshold``, overall and per class.

    Classes without any ground truth in the split are left out of the means (reported with
    ``n_gt`` 0). ``dets`` should hold every detection down to a low score (0.001) for AP.
    """
    if len(dets) != len(truths):
        raise ValueError(f"{len(dets)} detection lists for {len(truths)} images")
    per_class = {}
    for c, name in enumerate(class_names):
        all_scores, all_tp, n_gt = [], [], 0
        for d, g in zip(dets, truths, strict=True):
            s, tp, n = _match(d, g, c, IOU_THRESHOLDS)
            all_scores.append(s)
            all_tp.append(tp)
            n_gt += n
        scores = np.concatenate(all_scores) if all_scores else np.zeros(0)
        tp = np.concatenate(all_tp) if all_tp else np.zeros((0, len(IOU_THRESHOLDS)), bool)
        order = np.argsort(-scores, kind="stable")
        scores, tp = scores[order], tp[order]
        aps = []
        for t in range(len(IOU_THRESHOLDS)):
            ctp = np.cumsum(tp[:, t])
            cfp = np.cumsum(~tp[:, t])
            rec = ctp / max(n_gt, 1)
            prec = ctp / np.maximum(ctp + cfp, 1)
            aps.append(average_precision(rec, prec) if n_gt else 0.0)
        keep = scores >= conf_threshold
        tp_at = int(tp[keep, 0].sum())
        n_det = int(keep.sum())
        per_class[name] = {
            "ap50": aps[0], "ap50_95": float(np.mean(aps)),
            "precision": tp_at / n_det if n_det else (1.0 if n_gt == 0 else 0.0),
            "recall": tp_at / n_gt if n_gt else 1.0,
            "n_gt": n_gt, "n_det": n_det,
        }
    present = [v for v in per_class.values() if v["n_gt"] > 0]

    def mean(key: str) -> float:
        return float(np.mean([v[key] for v in present])) if present else 0.0

    return {"map50": mean("ap50"), "map50_95": mean("ap50_95"), "precision": mean("precision"),
            "recall": mean("recall"), "per_class": per_class, "images": len(truths),
            "conf_threshold": conf_threshold, "frames": frame_rates(dets, truths, class_names, conf_threshold)}


def frame_rates(dets: list[ImageDetections], truths: list[ImageTruth], class_names: list[str] | tuple[str, ...],
                conf_threshold: float, confusion_overlap: float = 0.5) -> dict:
    """What a robot notices frame by frame, at the operating threshold: per class, the share of the frames
    without that class in which it is boxed anyway (``false_alarm``), and per pair "a->b" the share of the
    frames showing an ``a`` in which a ``b`` box lies on one (covering at least ``confusion_overlap`` of the
    smaller of the two: a real person, or part of one, called a robot). Shares are of the frames that
    qualify (counted in ``frames_without`` and ``frames_with``)."""
    false_alarm, without, with_, confused = {}, {}, {}, {}
    for c, name in enumerate(class_names):
        n_without = hits = 0
        for d, g in zip(dets, truths, strict=True):
            if np.any(g.classes == c):
                continue
            n_without += 1
            hits += bool(np.any((d.classes == c) & (d.scores >= conf_threshold)))
        without[name] = n_without
        false_alarm[name] = hits / n_without if n_without else 0.0
    for a, name_a in enumerate(class_names):
        frames_a = [(d, g) for d, g in zip(dets, truths, strict=True) if np.any(g.classes == a)]
        with_[name_a] = len(frames_a)
        for b, name_b in enumerate(class_names):
            if a == b or not frames_a:
                continue
            n = 0
            for d, g in frames_a:
                boxes = d.boxes[(d.classes == b) & (d.scores >= conf_threshold)]
                n += bool(len(boxes) and np.any(box_overlap(boxes, g.boxes[g.classes == a]) >= confusion_overlap))
            confused[f"{name_a}->{name_b}"] = n / len(frames_a)
    return {"false_alarm": false_alarm, "confused": confused, "frames_without": without, "frames_with": with_}
