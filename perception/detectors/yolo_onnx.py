"""YOLO detectors exported to ONNX, run with onnxruntime (no torch at run time).

Reads the three output layouts ultralytics and the YOLOv5 repository export:

* YOLOv8 / YOLO11: ``[1, 4 + nc, N]``: cx, cy, w, h in input pixels, then nc class scores
  (already sigmoid, no objectness);
* YOLOv5: ``[1, N, 5 + nc]``: cx, cy, w, h, objectness, nc class scores (confidence =
  objectness x class score);
* end-to-end (YOLOv10, YOLO26, ``nms=True`` exports): ``[1, K, 6]``: x1, y1, x2, y2, score, class,
  already suppressed.

The layout is told apart by the output shape and the number of classes from the model's
``names`` metadata; a shape that fits two layouts (YOLOv5 with one class is ``[1, N, 6]``, like an
end-to-end output) is settled by the ``end2end`` metadata or by ``layout=``, and refused otherwise.
Preprocessing is the shared letterbox (:mod:`perception.detectors.letterbox`), so training and
inference see the same pixels.
"""

from __future__ import annotations

import ast
import logging
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from perception.detectors.base import Detection, DetectorError, check_fraction, check_frame, check_positive_int
from perception.detectors.letterbox import letterbox, to_input_tensor, unletterbox_boxes
from perception.detectors.onnx_session import DEFAULT_PROVIDERS, open_session

log = logging.getLogger(__name__)

LAYOUTS = ("v8", "v5", "end2end")
EXPECTED = ("[1, 4 + nc, N] (YOLOv8/YOLO11), [1, N, 5 + nc] (YOLOv5, with objectness) "
            "or [1, K, 6] (end-to-end: x1, y1, x2, y2, score, class)")
MAX_NMS = 30000  # candidates kept for NMS, by score
DEFAULT_IMGSZ = 640


# -- metadata ---------------------------------------------------------------------------------------------------
def parse_names(text: str | None) -> tuple[str, ...] | None:
    """Ultralytics' ``names`` metadata (``"{0: 'person', 1: 'robot'}"`` or a list) as a tuple; None if unusable."""
    if not text:
        return None
    try:
        value = ast.literal_eval(text)
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
        return None
    if isinstance(value, dict):
        try:
            keyed = {int(k): str(v) for k, v in value.items()}
        except (TypeError, ValueError):
            return None
        if not keyed or min(keyed) < 0:
            return None
        return tuple(keyed.get(i, f"class_{i}") for i in range(max(keyed) + 1))
    if isinstance(value, list | tuple) and value:
        return tuple(str(v) for v in value)
    return None


def _parse_int(text: str | None) -> int | None:
    try:
        value = ast.literal_eval(text) if text else None
    except (ValueError, SyntaxError):
        return None
    if isinstance(value, list | tuple) and value:
        value = max(value)
    return int(value) if isinstance(value, int | float) and value > 0 else None


def _parse_imgsz(text: str | None) -> tuple[int, int] | None:
    try:
        value = ast.literal_eval(text) if text else None
    except (ValueError, SyntaxError):
        return None
    if isinstance(value, int) and value > 0:
        return (value, value)
    if isinstance(value, list | tuple) and len(value) == 2 and all(isinstance(v, int) and v > 0 for v in value):
        return (int(value[0]), int(value[1]))
    return None


def _parse_bool(text: str | None) -> bool | None:
    if text is None:
        return None
    return text.strip().lower() in ("true", "1", "yes")


# -- layouts ----------------------------------------------------------------------------------------------------
def _dim(d: Any) -> int | None:
    return d if isinstance(d, int) and d >= 0 else None


def resolve_layout(shape: Sequence[Any], nc: int | None, end2end: bool | None = None,
                   layout: str | None = None) -> tuple[str, int | None]:
    """Which layout an output of ``shape`` is, and the class count it implies.

    ``nc`` comes from the model's names (None when it has none); ``end2end`` from its metadata.
    Raises DetectorError (without the model path; the caller adds it) when no layout fits or
    more than one does.
    """
    shape = [_dim(d) for d in shape]
    if layout is not None and layout not in LAYOUTS:
        raise DetectorError(f"layout must be one of {', '.join(LAYOUTS)} (got {layout!r})")
    if len(shape) != 3 or (shape[0] is not None and shape[0] != 1):
        raise DetectorError(f"output shape {shape} matches no supported layout; expected {EXPECTED}")
    a, b = shape[1], shape[2]
    fits: dict[str, int | None] = {}
    if nc is not None:
        if a == 4 + nc:
            fits["v8"] = nc
        if b == 5 + nc:
            fits["v5"] = nc
    else:  # no names: the class count is whatever the shape says
        if a is not None and a >= 5 and (b is None or b > a):
            fits["v8"] = a - 4
        if b is not None and b >= 6 and (a is None or a > b):
            fits["v5"] = b - 5
    if b == 6 and end2end is not False:
        fits["end2end"] = nc
    if end2end:
        fits = {k: v for k, v in fits.items() if k == "end2end"}
    if layout is not None:
        if layout not in fits:
            what = f" with {nc} classes" if nc is not None else ""
            raise DetectorError(f"output shape {shape} is not the {layout} layout{what}; expected {EXPECTED}")
        return layout, fits[layout]
    if not fits:
        what = f"nc = {nc} from the model's names" if nc is not None else "no class names in the metadata"
        raise DetectorError(f"output shape {shape} matches no supported layout ({what}); expected {EXPECTED}")
    if len(fits) > 1:
        raise DetectorError(f"output shape {shape} fits several layouts ({', '.join(fits)}); "
                            f"pass layout= one of them (or export with 'end2end' in the metadata)")
    (name, n), = fits.items()
    return name, n


def _xywh_to_xyxy(b: np.ndarray) -> np.ndarray:
    out = np.empty_like(b)
    half_w, half_h = b[:, 2] / 2, b[:, 3] / 2
    out[:, 0], out[:, 1] = b[:, 0] - half_w, b[:, 1] - half_h
    out[:, 2], out[:, 3] = b[:, 0] + half_w, b[:, 1] + half_h
    return out


def decode_v8(out: np.ndarray, conf: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(4 + nc, N)`` -> xyxy boxes (input pixels), scores, classes of the candidates scoring >= ``conf``."""
    cls = out[4:]
    best = cls.argmax(axis=0)
    scores = cls[best, np.arange(cls.shape[1])]
    keep = np.flatnonzero(scores >= conf)
    return _xywh_to_xyxy(out[:4, keep].T.astype(np.float64)), scores[keep].astype(np.float32), best[keep]


def decode_v5(out: np.ndarray, conf: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(N, 5 + nc)`` -> xyxy boxes, scores (objectness x class score), classes with score >= ``conf``."""
    out = out[out[:, 4] >= conf]  # the score can only be lower than the objectness
    cls = out[:, 5:] * out[:, 4:5]
    best = cls.argmax(axis=1) if cls.shape[1] else np.zeros(len(out), np.int64)
    scores = cls[np.arange(len(out)), best] if cls.shape[1] else out[:, 4]
    keep = np.flatnonzero(scores >= conf)
    return _xywh_to_xyxy(out[keep, :4].astype(np.float64)), scores[keep].astype(np.float32), best[keep]


def decode_end2end(out: np.ndarray, conf: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(K, 6)`` -> xyxy boxes, scores, classes with score >= ``conf``."""
    out = out[out[:, 4] >= conf]
    return out[:, :4].astype(np.float64), out[:, 4].astype(np.float32), np.rint(out[:, 5]).astype(np.int64)


DECODERS = {"v8": decode_v8, "v5": decode_v5, "end2end": decode_end2end}


def nms(boxes_xyxy: np.ndarray, scores: np.ndarray, classes: np.ndarray, iou_threshold: float,
        max_detections: int) -> np.ndarray:
    """Class-aware NMS (``cv2.dnn.NMSBoxesBatched``): indices kept, best score first."""
    if len(scores) == 0:
        return np.zeros(0, np.int64)
    xywh = boxes_xyxy.copy()
    xywh[:, 2:] -= xywh[:, :2]
    # no top_k: OpenCV applies it to the candidates before suppression, not to what survives
    idx = cv2.dnn.NMSBoxesBatched(xywh, scores.astype(np.float32), classes.astype(np.int32), 0.0,
                                  float(iou_threshold))
    idx = np.asarray(idx, dtype=np.int64).reshape(-1)
    return idx[np.argsort(-scores[idx], kind="stable")][:max_detections]


class YoloOnnxDetector:
    """A YOLO ONNX export behind the :class:`~perception.detectors.base.Detector` interface."""

    def __init__(self, model_path: str | Path, conf_threshold: float = 0.25, iou_threshold: float = 0.45,
                 classes: Sequence[str | int] | None = None, providers: Sequence[str] = DEFAULT_PROVIDERS,
                 threads: int = 1, max_detections: int = 100, input_shape: int | Sequence[int] | None = None,
                 layout: str | None = None, names: Sequence[str] | None = None) -> None:
        self.model_path = Path(model_path)
        self.conf_threshold = check_fraction("conf_threshold", conf_threshold)
        self.iou_threshold = check_fraction("iou_threshold", iou_threshold)
        self.threads = check_positive_int("threads", threads)
        self.max_detections = check_positive_int("max_detections", max_detections)
        path = self.model_path
        self.session = open_session(path, providers, self.threads, "yolo_onnx")
        self.provider = self.session.get_providers()[0]

        meta = self.session.get_modelmeta().custom_metadata_map
        self.metadata = dict(meta)
        meta_names = parse_names(meta.get("names"))
        if meta.get("names") and meta_names is None:
            log.warning("yolo_onnx: %s: cannot parse the 'names' metadata %r; using class_0...", path,
                        meta["names"][:80])
        self.stride = _parse_int(meta.get("stride")) or 32
        end2end = _parse_bool(meta.get("end2end"))

        # input
        inputs = self.session.get_inputs()
        if len(inputs) != 1:
            raise DetectorError(f"{path}: expected one image input, the model has {len(inputs)}: "
                                f"{[i.name for i in inputs]}")
        inp = inputs[0]
        self.input_name = inp.name
        if inp.type not in ("tensor(float)", "tensor(float16)"):
            raise DetectorError(f"{path}: input {inp.name!r} is {inp.type}; expected a float32 or float16 "
                                f"image tensor [1, 3, H, W]")
        self._input_dtype = np.float16 if inp.type == "tensor(float16)" else np.float32
        ishape = list(inp.shape)
        if len(ishape) != 4:
            raise DetectorError(f"{path}: input {inp.name!r} has shape {ishape} (rank {len(ishape)}); "
                                f"expected rank 4: [1, 3, H, W]")
        batch, channels, ih, iw = (_dim(d) for d in ishape)
        if channels != 3:
            raise DetectorError(f"{path}: input {inp.name!r} has shape {ishape}: {ishape[1]} channels; expected 3 "
                                f"(RGB) as [1, 3, H, W]")
        if batch not in (None, 1):
            raise DetectorError(f"{path}: input {inp.name!r} has a fixed batch of {batch}; expected 1 or dynamic")
        self.input_shape = self._input_hw(ih, iw, input_shape, _parse_imgsz(meta.get("imgsz")))

        # output
        outputs = self.session.get_outputs()
        self.output_name = outputs[0].name
        oshape = list(outputs[0].shape)
        if len(oshape) == 3 and (_dim(oshape[1]) is None or _dim(oshape[2]) is None):
            oshape = list(self._run(np.zeros((1, 3, *self.input_shape), self._input_dtype)).shape)
        if names is not None:
            meta_names = tuple(str(n) for n in names)
        nc = len(meta_names) if meta_names else None
        try:
            self.layout, nc = resolve_layout(oshape, nc, end2end, layout)
        except DetectorError as exc:
            raise DetectorError(f"{path}: output {self.output_name!r}: {exc}") from None
        self.names: tuple[str, ...] = meta_names or tuple(f"class_{i}" for i in range(nc or 0))
        self._output_shape = tuple(oshape)
        self.classes = self._class_filter(classes)
        self.last_timings_ms: dict[str, float] = {"preprocess": 0.0, "inference": 0.0, "postprocess": 0.0}

    def _input_hw(self, ih: int | None, iw: int | None, override, imgsz) -> tuple[int, int]:
        path = self.model_path
        if override is not None:
            if isinstance(override, int) and not isinstance(override, bool):
                override = (override, override)
            if (not isinstance(override, Sequence) or len(override) != 2
                    or not all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in override)):
                raise DetectorError(f"input_shape must be (height, width) or one size in pixels (got {override!r})")
            override = (int(override[0]), int(override[1]))
        if ih is not None and iw is not None:
            if override is not None and override != (ih, iw):
                raise DetectorError(f"{path}: the model's input is fixed at {ih}x{iw}; input_shape {override} "
                                    f"applies only to models with a dynamic input")
            return (ih, iw)
        hw = override or imgsz or (DEFAULT_IMGSZ, DEFAULT_IMGSZ)
        hw = (ih or hw[0], iw or hw[1])
        if hw[0] % self.stride or hw[1] % self.stride:
            raise DetectorError(f"{path}: input size {hw[0]}x{hw[1]} is not a multiple of the model stride "
                                f"{self.stride}")
        if override is None:
            log.info("yolo_onnx: %s has a dynamic input; running it at %dx%d", path.name, *hw)
        return hw

    def _class_filter(self, classes: Sequence[str | int] | None) -> np.ndarray | None:
        if classes is None:
            return None
        if isinstance(classes, str | int):
            classes = [classes]
        ids = []
        for c in classes:
            if isinstance(c, str):
                if c not in self.names:
                    raise DetectorError(f"{self.model_path}: class {c!r} is not in the model's names "
                                        f"{list(self.names)}")
                ids.append(self.names.index(c))
            elif isinstance(c, int | np.integer) and not isinstance(c, bool):
                if self.names and not 0 <= int(c) < len(self.names):
                    raise DetectorError(f"{self.model_path}: class id {c} is out of range 0..{len(self.names) - 1} "
                                        f"({list(self.names)})")
                ids.append(int(c))
            else:
                raise DetectorError(f"classes must hold class names or ids (got {c!r})")
        return np.array(sorted(set(ids)), dtype=np.int64)

    def __repr__(self) -> str:
        return (f"YoloOnnxDetector({str(self.model_path)!r}, layout={self.layout}, input={self.input_shape}, "
                f"names={list(self.names)}, provider={self.provider})")

    def _run(self, tensor: np.ndarray) -> np.ndarray:
        return self.session.run([self.output_name], {self.input_name: tensor})[0]

    def label(self, class_id: int) -> str:
        return self.names[class_id] if 0 <= class_id < len(self.names) else f"class_{class_id}"

    def detect(self, image: np.ndarray) -> list[Detection]:
        """Detections in ``image`` (uint8 BGR HxWx3 or grey HxW), best score first."""
        t0 = time.perf_counter()
        image = check_frame(image, "yolo_onnx")
        if image.ndim == 2:
            image = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
        boxed, transform = letterbox(image, self.input_shape)
        tensor = to_input_tensor(boxed)
        if self._input_dtype is not np.float32:
            tensor = tensor.astype(self._input_dtype)
        t1 = time.perf_counter()
        raw = self._run(tensor)
        t2 = time.perf_counter()
        dets = self.decode(raw, transform)
        t3 = time.perf_counter()
        self.last_timings_ms = {"preprocess": (t1 - t0) * 1e3, "inference": (t2 - t1) * 1e3,
                                "postprocess": (t3 - t2) * 1e3}
        return dets

    def decode(self, raw: np.ndarray, transform) -> list[Detection]:
        """The model's raw output for one image -> detections in original-image pixels."""
        raw = np.asarray(raw)
        if raw.ndim != 3 or raw.shape[0] != 1:
            raise DetectorError(f"{self.model_path}: output of shape {list(raw.shape)} at run time; expected "
                                f"{EXPECTED}")
        out = raw[0].astype(np.float32, copy=False)
        if self.layout == "v8" and out.shape[0] != self._output_shape[1]:
            raise DetectorError(f"{self.model_path}: output of shape {list(raw.shape)} at run time, expected "
                                f"[1, {self._output_shape[1]}, N]")
        if self.layout in ("v5", "end2end") and out.shape[1] != self._output_shape[2]:
            raise DetectorError(f"{self.model_path}: output of shape {list(raw.shape)} at run time, expected "
                                f"[1, N, {self._output_shape[2]}]")
        boxes, scores, classes = DECODERS[self.layout](out, self.conf_threshold)
        if self.classes is not None:
            keep = np.isin(classes, self.classes)
            boxes, scores, classes = boxes[keep], scores[keep], classes[keep]
        if len(scores) > MAX_NMS:
            top = np.argpartition(-scores, MAX_NMS)[:MAX_NMS]
            boxes, scores, classes = boxes[top], scores[top], classes[top]
        if self.layout == "end2end":  # already suppressed by the model
            order = np.argsort(-scores, kind="stable")[: self.max_detections]
        else:
            order = nms(boxes, scores, classes, self.iou_threshold, self.max_detections)
        mapped = unletterbox_boxes(boxes[order], transform, clip=True)
        dets = []
        for xyxy, s, c in zip(mapped, scores[order], classes[order], strict=True):
            if xyxy[2] - xyxy[0] <= 0 or xyxy[3] - xyxy[1] <= 0:
                continue  # entirely outside the image (in the padding)
            dets.append(Detection.from_xyxy(xyxy, float(s), int(c), self.label(int(c))))
        return dets
