"""Post-processing of the YOLOv8 output layout: score filter, class-aware NMS (OpenCV, no torchvision)."""

from __future__ import annotations

import cv2
import numpy as np

from perception.detection_metrics import ImageDetections


def postprocess(out: np.ndarray, conf: float = 0.25, iou: float = 0.6, max_det: int = 300
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``out`` (4 + nc, N) cx, cy, w, h, scores -> xyxy boxes (K, 4), scores (K,), classes (K,), best first.

    One class per anchor (its best), as the runtime does.
    """
    out = np.asarray(out, dtype=np.float32)
    scores_all = out[4:]
    cls = scores_all.argmax(0)
    scores = scores_all[cls, np.arange(out.shape[1])]
    keep = scores >= conf
    if not keep.any():
        return np.zeros((0, 4), np.float32), np.zeros(0, np.float32), np.zeros(0, np.int64)
    b = out[:4, keep].T
    scores, cls = scores[keep], cls[keep]
    if len(scores) > 3000:  # cap the NMS input like ultralytics' max_nms
        top = np.argsort(-scores)[:3000]
        b, scores, cls = b[top], scores[top], cls[top]
    xywh = np.concatenate([b[:, :2] - b[:, 2:] / 2, b[:, 2:]], 1)
    idx = cv2.dnn.NMSBoxesBatched(xywh.tolist(), scores.tolist(), cls.tolist(), float(conf), float(iou),
                                  top_k=max_det)
    idx = np.asarray(idx, dtype=np.int64).reshape(-1)
    idx = idx[np.argsort(-scores[idx], kind="stable")][:max_det]
    xyxy = np.concatenate([b[idx, :2] - b[idx, 2:] / 2, b[idx, :2] + b[idx, 2:] / 2], 1)
    return xyxy.astype(np.float32), scores[idx].astype(np.float32), cls[idx].astype(np.int64)


def to_detections(out: np.ndarray, conf: float = 0.001, iou: float = 0.6, max_det: int = 300) -> ImageDetections:
    b, s, c = postprocess(out, conf, iou, max_det)
    return ImageDetections(b, s, c)
