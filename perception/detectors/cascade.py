"""A cascade of boosted classifiers (``cv2.CascadeClassifier``): the Haider thesis's object detector.

The thesis detects its objects of interest with Viola and Jones's cascade of boosted classifiers on
multi-block LBP features. Any OpenCV cascade XML works here, LBP or Haar (``opencv_traincascade``'s
format or the old Haar one); ``models/person_lbp_cascade.xml`` is the LBP person cascade trained on
this project's synthetic RGB images (``models/training/train_cascade.py``; see the model card).

Detection is ``detectMultiScale3`` on the grey image with ``minNeighbors=0`` and
``outputRejectLevels=True``: every window that passes all stages, with its last stage's sum (the
level weight). Those windows are then grouped as ``detectMultiScale`` groups them
(``cv2.groupRectangles`` with ``min_neighbors`` and eps 0.2), and each group scores

    score = (1 - exp(-neighbours / neighbour_scale)) * sigmoid(weight_gain * margin)

where ``neighbours`` is how many windows the group merged and ``margin`` the best level weight of
its windows above the last stage's threshold (``grouping="nms"`` keeps the best window of each
neighbourhood instead, its neighbours being the windows with IoU >= 0.5 to it). A cascade has no
calibrated confidence: the number
of overlapping accepting windows is its usual one (more neighbours, surer), and the margin breaks
ties between groups of the same size. Scores lie in (0, 1) and rise with both. Of this formula,
neighbour count alone, margin alone and their product, the formula ranked best on a validation set
(seed 4, not the test split). A weak cascade accepts very many windows: beyond ``max_windows`` only
the ones with the highest level weights are grouped.

Defaults (``scale_factor`` 1.2, ``min_neighbors`` 1, rectangle grouping) were chosen on that
validation set: scale 1.2 scored a higher AP than 1.1 and ran 2.5 times faster.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from perception.detection_metrics import box_iou
from perception.detectors.base import Detection, DetectorError, check_fraction, check_frame, check_positive_int

DEFAULT_MODEL = Path(__file__).resolve().parents[2] / "models" / "person_lbp_cascade.xml"
GROUP_EPS = 0.2  # what detectMultiScale uses


def _size(name: str, value: object) -> tuple[int, int] | None:
    if value is None:
        return None
    if (not isinstance(value, Sequence) or isinstance(value, str) or len(value) != 2
            or not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in value)):
        raise DetectorError(f"{name} must be (width, height) in whole pixels > 0, or None (got {value!r})")
    return (int(value[0]), int(value[1]))


def read_cascade_info(path: Path) -> tuple[tuple[int, int] | None, float | None, int]:
    """(window W x H, last stage's threshold, number of stages) from a new-format cascade XML; Nones if old format."""
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        node = fs.getNode("cascade")
        if node.empty() or node.getNode("stages").empty():
            return None, None, 0
        stages = node.getNode("stages")
        last = stages.at(stages.size() - 1).getNode("stageThreshold")
        window = (int(node.getNode("width").real()), int(node.getNode("height").real()))
        return window, (None if last.empty() else float(last.real())), int(stages.size())
    finally:
        fs.release()


class CascadeDetector:
    """Objects of one class found by an OpenCV cascade XML, labelled ``class_name``."""

    def __init__(self, model_path: str | Path = DEFAULT_MODEL, scale_factor: float = 1.2, min_neighbors: int = 1,
                 min_size: Sequence[int] | None = None, max_size: Sequence[int] | None = None,
                 class_name: str = "person", conf_threshold: float = 0.0, max_detections: int = 100,
                 neighbour_scale: float = 8.0, weight_gain: float = 1.0, grouping: str = "rectangles",
                 nms_iou: float = 0.4, max_windows: int = 5000) -> None:
        self.model_path = Path(model_path)
        self.window, self.last_threshold, self.n_stages = None, None, 0
        path = self.model_path
        if not path.is_file():
            raise DetectorError(f"cascade: no cascade XML at {path}" + (" (a folder)" if path.is_dir() else ""))
        try:
            self.classifier = cv2.CascadeClassifier(str(path))
        except (cv2.error, SystemError) as exc:  # cv2 raises SystemError for some malformed XML
            cause = exc.__cause__ or exc.__context__ or exc
            raise DetectorError(f"cascade: {path} is not a readable OpenCV cascade XML "
                                f"({str(cause).strip().splitlines()[-1]})") from None
        if self.classifier.empty():
            raise DetectorError(f"cascade: {path} holds no OpenCV cascade (expected the XML opencv_traincascade "
                                f"writes, LBP or Haar)")
        try:
            self.window, self.last_threshold, self.n_stages = read_cascade_info(path)
        except (cv2.error, SystemError):
            self.window, self.last_threshold, self.n_stages = None, None, 0
        if isinstance(scale_factor, bool) or not isinstance(scale_factor, int | float) or not scale_factor > 1.0:
            raise DetectorError(f"scale_factor must be a number > 1 (got {scale_factor!r})")
        self.scale_factor = float(scale_factor)
        if isinstance(min_neighbors, bool) or not isinstance(min_neighbors, int) or min_neighbors < 0:
            raise DetectorError(f"min_neighbors must be an integer >= 0 (got {min_neighbors!r})")
        self.min_neighbors = min_neighbors
        self.min_size = _size("min_size", min_size)
        self.max_size = _size("max_size", max_size)
        if self.min_size and self.max_size and (self.max_size[0] < self.min_size[0]
                                                or self.max_size[1] < self.min_size[1]):
            raise DetectorError(f"max_size {self.max_size} is smaller than min_size {self.min_size}")
        if not isinstance(class_name, str) or not class_name:
            raise DetectorError(f"class_name must be a non-empty string (got {class_name!r})")
        self.conf_threshold = check_fraction("conf_threshold", conf_threshold)
        self.max_detections = check_positive_int("max_detections", max_detections)
        for name, v in (("neighbour_scale", neighbour_scale), ("weight_gain", weight_gain)):
            if isinstance(v, bool) or not isinstance(v, int | float) or not v > 0:
                raise DetectorError(f"{name} must be a number > 0 (got {v!r})")
        self.neighbour_scale, self.weight_gain = float(neighbour_scale), float(weight_gain)
        if grouping not in ("rectangles", "nms"):
            raise DetectorError(f"grouping must be 'rectangles' or 'nms' (got {grouping!r})")
        self.grouping = grouping
        if isinstance(nms_iou, bool) or not isinstance(nms_iou, int | float) or not 0 < nms_iou <= 1:
            raise DetectorError(f"nms_iou must be a number in (0, 1] (got {nms_iou!r})")
        self.nms_iou = float(nms_iou)
        if isinstance(max_windows, bool) or not isinstance(max_windows, int) or max_windows < 1:
            raise DetectorError(f"max_windows must be a positive integer (got {max_windows!r})")
        self.max_windows = max_windows
        self.names: tuple[str, ...] = (class_name,)
        self.last_timings_ms: dict[str, float] = {"preprocess": 0.0, "inference": 0.0, "postprocess": 0.0}

    def __repr__(self) -> str:
        return (f"CascadeDetector({str(self.model_path)!r}, window={self.window}, stages={self.n_stages}, "
                f"scale_factor={self.scale_factor}, min_neighbors={self.min_neighbors})")

    def raw_windows(self, grey: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every window that passes all stages (x, y, w, h) and its last stage's sum."""
        kwargs = {}
        if self.min_size:
            kwargs["minSize"] = self.min_size
        if self.max_size:
            kwargs["maxSize"] = self.max_size
        rects, _, weights = self.classifier.detectMultiScale3(
            grey, scaleFactor=self.scale_factor, minNeighbors=0, outputRejectLevels=True, **kwargs)
        rects = np.asarray(rects, np.int32).reshape(-1, 4)
        weights = np.asarray(weights, np.float64).reshape(-1)
        order = np.lexsort((rects[:, 1], rects[:, 0], rects[:, 3], rects[:, 2]))  # cv2's threads finish in any order
        rects, weights = rects[order], weights[order]
        if len(rects) > self.max_windows:  # a weak cascade: keep the surest windows, so grouping stays cheap
            keep = np.sort(np.argsort(-weights, kind="stable")[: self.max_windows])
            rects, weights = rects[keep], weights[keep]
        return rects, weights

    def score(self, neighbours: np.ndarray, margin: np.ndarray) -> np.ndarray:
        """The module docstring's score, from neighbour counts and level-weight margins."""
        n = np.asarray(neighbours, np.float64)
        m = np.asarray(margin, np.float64)
        return (1.0 - np.exp(-n / self.neighbour_scale)) / (1.0 + np.exp(-self.weight_gain * m))

    def group(self, rects: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Grouped boxes (x, y, w, h), their neighbour counts and best margins (0 without a threshold)."""
        base = self.last_threshold or 0.0
        if len(rects) == 0:
            return np.zeros((0, 4)), np.zeros(0), np.zeros(0)
        if self.grouping == "nms":
            return self._nms_group(rects, weights - base)
        if self.min_neighbors == 0:
            return rects.astype(np.float64), np.ones(len(rects)), weights - base
        grouped, counts = cv2.groupRectangles(rects.tolist(), self.min_neighbors, GROUP_EPS)
        grouped = np.asarray(grouped, np.float64).reshape(-1, 4)
        counts = np.asarray(counts, np.float64).reshape(-1)
        if not len(grouped):
            return grouped, counts, np.zeros(0)
        # each raw window goes to the group it overlaps most; a group's margin is its windows' best
        a = np.column_stack([rects[:, :2], rects[:, :2] + rects[:, 2:]]).astype(np.float64)
        b = np.column_stack([grouped[:, :2], grouped[:, :2] + grouped[:, 2:]])
        lt = np.maximum(a[:, None, :2], b[None, :, :2])
        rb = np.minimum(a[:, None, 2:], b[None, :, 2:])
        inter = np.prod(np.clip(rb - lt, 0, None), axis=2)
        union = np.prod(a[:, 2:] - a[:, :2], 1)[:, None] + np.prod(b[:, 2:] - b[:, :2], 1)[None, :] - inter
        iou = inter / np.maximum(union, 1e-9)
        owner = np.argmax(iou, axis=1)
        hit = iou[np.arange(len(a)), owner] > 0
        margins = np.full(len(grouped), -np.inf)
        np.maximum.at(margins, owner[hit], (weights - base)[hit])
        margins[~np.isfinite(margins)] = 0.0
        return grouped, counts, margins

    def _nms_group(self, rects: np.ndarray, margins: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The best window of each neighbourhood (NMS on the margin); neighbours: windows with IoU >= 0.5 to it."""
        ranked = (margins - margins.min()).astype(np.float32)  # NMSBoxes wants scores >= its threshold 0
        keep = np.asarray(cv2.dnn.NMSBoxes(rects.tolist(), ranked.tolist(), 0.0, self.nms_iou),
                          np.int64).reshape(-1)
        if not len(keep):
            return np.zeros((0, 4)), np.zeros(0), np.zeros(0)
        xyxy = np.column_stack([rects[:, :2], rects[:, :2] + rects[:, 2:]]).astype(np.float64)
        counts = (box_iou(xyxy[keep], xyxy) >= 0.5).sum(1).astype(np.float64)
        ok = counts > self.min_neighbors
        return rects[keep][ok].astype(np.float64), counts[ok], margins[keep][ok]

    def detect(self, image: np.ndarray) -> list[Detection]:
        """Objects in a BGR or grey frame, best score first."""
        t0 = time.perf_counter()
        image = check_frame(image, "cascade")
        grey = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY) if image.ndim == 3 else image
        t1 = time.perf_counter()
        rects, weights = self.raw_windows(grey)
        t2 = time.perf_counter()
        boxes, counts, margins = self.group(rects, weights)
        scores = self.score(counts, margins)
        order = np.argsort(-scores, kind="stable")
        dets = [Detection(tuple(float(v) for v in boxes[i]), float(scores[i]), 0, self.names[0])
                for i in order if scores[i] >= self.conf_threshold][: self.max_detections]
        t3 = time.perf_counter()
        self.last_timings_ms = {"preprocess": (t1 - t0) * 1e3, "inference": (t2 - t1) * 1e3,
                                "postprocess": (t3 - t2) * 1e3}
        return dets

