"""MediaPipe's BlazePose person detector (converted to ONNX), with its own SSD decoding and full-body boxes.

The model (``models/person_blazepose.onnx``, made by ``models/training/convert_tflite.py``; see
``models/person_blazepose.md``) was trained by Google on real photographs, which the project's
simulator-trained YOLO is not. It outputs, for each of 2254 SSD anchors, a logit and 12 regressors:
a box centre and size and four keypoints, all in input pixels relative to the anchor centre.

What the model's box is not: its size is a near-constant 0.2 x the input (44.8 px), whatever the
person's size; MediaPipe ignores it and builds its pose region from the "alignment" keypoints: 0 the
mid-hip and 1 a point above the head whose distance ``r`` from the hip is the radius of a circle
around the whole body (2 and 3: mid-shoulder and its upper-body point). MediaPipe's region of interest
is the square of side ``2 r x 1.25`` centred on the hip, turned along hip -> point 1; it is loose
on purpose (the landmark model needs margins). A person box that can match a hand-drawn one is
tighter: here it is the rectangle along that axis from ``BODY_DOWN r`` below the hip to ``BODY_UP r``
above it and ``BODY_HALF_WIDTH r`` either side, as an upright box in the image, clipped to it.
The model's own box then serves as a sanity check: its centre must lie inside that rectangle (a
detection whose keypoints and box disagree is dropped).

Suppression is MediaPipe's weighted NMS on the model's boxes (the head region, which stays apart for
people side by side where full-body boxes overlap), but every cluster above the threshold is kept,
not only the best (MediaPipe tracks one person; the mission needs everyone it can see).
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from perception.detectors.base import Detection, DetectorError, check_fraction, check_frame, check_positive_int
from perception.detectors.letterbox import letterbox, to_input_tensor, unletterbox_boxes
from perception.detectors.onnx_session import DEFAULT_PROVIDERS, open_session

log = logging.getLogger(__name__)

DEFAULT_MODEL = "models/person_blazepose.onnx"
PROJECT_ROOT = Path(__file__).resolve().parents[2]
INPUT_SIZE = 224
# MediaPipe's SsdAnchorsCalculatorOptions for pose detection (pose_detection_cpu.pbtxt). With
# fixed_anchor_size every anchor is 1 x 1, so min/max scale only document the source; what matters is
# 2 anchors per cell for each layer (aspect ratio 1 plus the interpolated one), layers of one stride merged.
ANCHOR_OPTIONS = {"num_layers": 5, "min_scale": 0.1484375, "max_scale": 0.75, "input_size": INPUT_SIZE,
                  "strides": (8, 16, 32, 32, 32), "aspect_ratios": (1.0,), "fixed_anchor_size": True,
                  "anchor_offset": 0.5, "interpolated_scale_aspect_ratio": 1.0}
NUM_ANCHORS = 2254
NUM_KEYPOINTS = 4
SCALE = float(INPUT_SIZE)  # x/y/w/h scale of the regressors (TensorsToDetectionsCalculator)
SCORE_CLIP = 100.0
PAD_VALUE = 0  # MediaPipe letterboxes with BORDER_ZERO
# the full-body rectangle in units of r (hip to keypoint 1), along and across the body axis
BODY_DOWN = 1.0
BODY_UP = 1.05
BODY_HALF_WIDTH = 0.4
MIN_RADIUS_PX = 2.0  # in input pixels: a smaller "body" is noise


def ssd_anchors(strides: Sequence[int] = ANCHOR_OPTIONS["strides"], input_size: int = INPUT_SIZE,
                offset: float = 0.5, per_layer: int = 2) -> np.ndarray:
    """Anchor centres (N, 2) as fractions of the input, in the model's output order (cell row, column, anchor)."""
    centres = []
    k = 0
    while k < len(strides):
        same = 1
        while k + same < len(strides) and strides[k + same] == strides[k]:
            same += 1
        cells = -(-input_size // strides[k])
        ys, xs = np.mgrid[0:cells, 0:cells]
        grid = np.stack([(xs + offset) / cells, (ys + offset) / cells], axis=-1).reshape(-1, 1, 2)
        centres.append(np.repeat(grid, per_layer * same, axis=1).reshape(-1, 2))
        k += same
    return np.concatenate(centres).astype(np.float64)


def decode(regressors: np.ndarray, logits: np.ndarray, anchors: np.ndarray, conf: float
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Raw outputs -> (boxes xyxy, keypoints (K, 4, 2), scores) in input pixels for anchors scoring >= ``conf``.

    Scores are ``sigmoid(clip(logit, -100, 100))``; centres and keypoints are offsets from the anchor
    (``value / 224 + anchor``, times 224 for pixels), sizes ``value / 224`` (anchors are 1 x 1).
    """
    reg = np.asarray(regressors, np.float64).reshape(-1, 4 + 2 * NUM_KEYPOINTS)
    logit = np.clip(np.asarray(logits, np.float64).reshape(-1), -SCORE_CLIP, SCORE_CLIP)
    if len(reg) != len(anchors) or len(logit) != len(anchors):
        raise DetectorError(f"blazepose_onnx: {len(reg)} regressors and {len(logit)} scores for {len(anchors)} "
                            f"anchors")
    scores = 1.0 / (1.0 + np.exp(-logit))
    keep = np.flatnonzero(scores >= conf)
    reg, a, scores = reg[keep], anchors[keep] * SCALE, scores[keep]
    centre = reg[:, 0:2] + a
    half = reg[:, 2:4] / 2
    boxes = np.concatenate([centre - half, centre + half], axis=1)
    keypoints = reg[:, 4:].reshape(-1, NUM_KEYPOINTS, 2) + a[:, None, :]
    return boxes, keypoints, scores


def _iou_one(box: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    lt = np.maximum(box[:2], boxes[:, :2])
    rb = np.minimum(box[2:], boxes[:, 2:])
    inter = np.prod(np.clip(rb - lt, 0, None), axis=1)
    area = np.prod(box[2:] - box[:2])
    areas = np.prod(boxes[:, 2:] - boxes[:, :2], axis=1)
    return inter / np.maximum(area + areas - inter, 1e-12)


def weighted_nms(boxes: np.ndarray, keypoints: np.ndarray, scores: np.ndarray, iou_threshold: float,
                 max_detections: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """MediaPipe's WEIGHTED suppression: each cluster (IoU > threshold with its best) becomes the score-weighted
    mean of its boxes and keypoints, with the best's score. Clusters best first, all of them kept."""
    order = np.argsort(-scores, kind="stable")
    boxes, keypoints, scores = boxes[order], keypoints[order], scores[order]
    alive = np.ones(len(scores), bool)
    out_b, out_k, out_s = [], [], []
    for i in range(len(scores)):
        if not alive[i]:
            continue
        members = np.flatnonzero(alive)
        members = members[_iou_one(boxes[i], boxes[members]) > iou_threshold]
        members = np.union1d(members, [i])
        w = scores[members] / scores[members].sum()
        out_b.append(w @ boxes[members])
        out_k.append(np.tensordot(w, keypoints[members], axes=1))
        out_s.append(scores[i])
        alive[members] = False
        if len(out_s) == max_detections:
            break
    if not out_s:
        return np.zeros((0, 4)), np.zeros((0, NUM_KEYPOINTS, 2)), np.zeros(0)
    return np.array(out_b), np.array(out_k), np.array(out_s)


def body_boxes(keypoints: np.ndarray, boxes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Full-body boxes (xyxy, input pixels) from the alignment keypoints, and which pass the sanity check.

    The check: the model's own box centre lies inside the turned body rectangle, and ``r`` is not tiny.
    """
    hip, top = keypoints[:, 0], keypoints[:, 1]
    axis = top - hip
    r = np.hypot(axis[:, 0], axis[:, 1])
    u = axis / np.maximum(r, 1e-9)[:, None]
    n = np.stack([-u[:, 1], u[:, 0]], axis=1)
    along = np.array([-BODY_DOWN, BODY_UP])
    across = np.array([-BODY_HALF_WIDTH, BODY_HALF_WIDTH])
    corners = (hip[:, None, None, :] + r[:, None, None, None]
               * (along[None, :, None, None] * u[:, None, None, :] + across[None, None, :, None] * n[:, None, None, :]))
    corners = corners.reshape(len(hip), 4, 2)
    out = np.concatenate([corners.min(axis=1), corners.max(axis=1)], axis=1)
    rel = (boxes[:, 0:2] + boxes[:, 2:4]) / 2 - hip
    a = np.einsum("ij,ij->i", rel, u) / np.maximum(r, 1e-9)
    c = np.einsum("ij,ij->i", rel, n) / np.maximum(r, 1e-9)
    ok = (r >= MIN_RADIUS_PX) & (a >= -BODY_DOWN) & (a <= BODY_UP) & (np.abs(c) <= BODY_HALF_WIDTH)
    return out, ok


# the lowest threshold at which the real check set's tuning split (datasets/real_check, val) has a person box on
# at most 5 % of its frames without people: 1.7 % there, and recall 0.77 (MediaPipe's own 0.5: 55 %, 0.90)
DEFAULT_CONF = 0.75


class BlazePoseDetector:
    """BlazePose behind the :class:`~perception.detectors.base.Detector` interface: one class, ``person``."""

    names = ("person",)

    def __init__(self, model_path: str | Path = DEFAULT_MODEL, conf_threshold: float = DEFAULT_CONF,
                 iou_threshold: float = 0.3, threads: int = 1, providers: Sequence[str] = DEFAULT_PROVIDERS,
                 max_detections: int = 10) -> None:
        self.conf_threshold = check_fraction("conf_threshold", conf_threshold)
        self.iou_threshold = check_fraction("iou_threshold", iou_threshold)
        self.threads = check_positive_int("threads", threads)
        self.max_detections = check_positive_int("max_detections", max_detections)
        path = Path(model_path)
        if not path.is_absolute() and not path.exists() and (PROJECT_ROOT / path).exists():
            path = PROJECT_ROOT / path  # the committed model, from any working directory
        self.model_path = path
        self.session = open_session(path, providers, self.threads, "blazepose_onnx")
        self.provider = self.session.get_providers()[0]
        self.metadata = dict(self.session.get_modelmeta().custom_metadata_map)
        inputs, outputs = self.session.get_inputs(), self.session.get_outputs()
        if len(inputs) != 1 or list(inputs[0].shape) != [1, 3, INPUT_SIZE, INPUT_SIZE]:
            raise DetectorError(f"{path}: expected one input [1, 3, {INPUT_SIZE}, {INPUT_SIZE}], the model has "
                                f"{[(i.name, i.shape) for i in inputs]}")
        self.input_name = inputs[0].name
        shapes = {o.name: list(o.shape) for o in outputs}
        want = {"regressors": [1, NUM_ANCHORS, 4 + 2 * NUM_KEYPOINTS], "scores": [1, NUM_ANCHORS, 1]}
        if shapes != want:
            raise DetectorError(f"{path}: outputs {shapes}; expected {want} (a models/training/convert_tflite.py "
                                f"conversion of MediaPipe's pose_detection.tflite)")
        self.anchors = ssd_anchors()
        self.last_timings_ms: dict[str, float] = {"preprocess": 0.0, "inference": 0.0, "postprocess": 0.0}

    def __repr__(self) -> str:
        return f"BlazePoseDetector({str(self.model_path)!r}, provider={self.provider})"

    def detect(self, image: np.ndarray) -> list[Detection]:
        """Person detections in ``image`` (uint8 BGR HxWx3 or grey HxW), best score first."""
        t0 = time.perf_counter()
        image = check_frame(image, "blazepose_onnx")
        if image.ndim == 2:
            image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
        boxed, transform = letterbox(image, (INPUT_SIZE, INPUT_SIZE), pad_value=PAD_VALUE)
        tensor = to_input_tensor(boxed)
        t1 = time.perf_counter()
        regressors, logits = self.session.run(["regressors", "scores"], {self.input_name: tensor})
        t2 = time.perf_counter()
        dets = self.decode(regressors, logits, transform)
        t3 = time.perf_counter()
        self.last_timings_ms = {"preprocess": (t1 - t0) * 1e3, "inference": (t2 - t1) * 1e3,
                                "postprocess": (t3 - t2) * 1e3}
        return dets

    def decode(self, regressors: np.ndarray, logits: np.ndarray, transform) -> list[Detection]:
        """Raw outputs for one image -> person detections in original-image pixels."""
        boxes, keypoints, scores = decode(regressors, logits, self.anchors, self.conf_threshold)
        boxes, keypoints, scores = weighted_nms(boxes, keypoints, scores, self.iou_threshold, self.max_detections)
        body, ok = body_boxes(keypoints, boxes)
        mapped = unletterbox_boxes(body[ok], transform, clip=True)
        dets = []
        for xyxy, s in zip(mapped, scores[ok], strict=True):
            if xyxy[2] - xyxy[0] <= 0 or xyxy[3] - xyxy[1] <= 0:
                continue  # entirely in the padding
            dets.append(Detection.from_xyxy(xyxy, float(s), 0, "person"))
        return dets
