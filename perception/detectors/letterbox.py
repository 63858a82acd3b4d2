"""Letterbox preprocessing shared by training and inference, so a model sees the same pixels in both.

Same convention as ultralytics: scale to fit, centre, pad with grey 114; boxes map back with
:func:`unletterbox_boxes`.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

PAD_VALUE = 114


@dataclass(frozen=True)
class LetterboxTransform:
    scale: float  # input pixels per original pixel
    pad_x: float  # left padding in input pixels
    pad_y: float  # top padding
    orig_shape: tuple[int, int]  # (h, w) of the original image


def letterbox(img: np.ndarray, new_shape: tuple[int, int], pad_value: int = PAD_VALUE
              ) -> tuple[np.ndarray, LetterboxTransform]:
    """Resize ``img`` to fit ``new_shape`` (h, w) keeping its aspect ratio and pad the rest, centred."""
    h, w = img.shape[:2]
    nh, nw = new_shape
    scale = min(nh / h, nw / w)
    rh, rw = int(round(h * scale)), int(round(w * scale))
    resized = cv2.resize(img, (rw, rh), interpolation=cv2.INTER_LINEAR) if (rh, rw) != (h, w) else img
    dh, dw = (nh - rh) / 2, (nw - rw) / 2
    top, bottom = int(round(dh - 0.1)), int(round(dh + 0.1))
    left, right = int(round(dw - 0.1)), int(round(dw + 0.1))
    value = (pad_value,) * (img.shape[2] if img.ndim == 3 else 1)
    out = cv2.copyMakeBorder(resized, top, bottom, left, right, cv2.BORDER_CONSTANT, value=value)
    return out, LetterboxTransform(scale, float(left), float(top), (h, w))


def letterbox_boxes(boxes_xyxy: np.ndarray, t: LetterboxTransform) -> np.ndarray:
    """Original-image boxes to model-input boxes."""
    b = np.asarray(boxes_xyxy, dtype=np.float64).reshape(-1, 4).copy()
    b[:, [0, 2]] = b[:, [0, 2]] * t.scale + t.pad_x
    b[:, [1, 3]] = b[:, [1, 3]] * t.scale + t.pad_y
    return b


def unletterbox_boxes(boxes_xyxy: np.ndarray, t: LetterboxTransform, clip: bool = True) -> np.ndarray:
    """Model-input boxes back to original-image pixels (clipped to the image)."""
    b = np.asarray(boxes_xyxy, dtype=np.float64).reshape(-1, 4).copy()
    b[:, [0, 2]] = (b[:, [0, 2]] - t.pad_x) / t.scale
    b[:, [1, 3]] = (b[:, [1, 3]] - t.pad_y) / t.scale
    if clip:
        h, w = t.orig_shape
        b[:, [0, 2]] = b[:, [0, 2]].clip(0, w)
        b[:, [1, 3]] = b[:, [1, 3]].clip(0, h)
    return b


def to_input_tensor(img_bgr: np.ndarray) -> np.ndarray:
    """Letterboxed BGR (or grey) uint8 image to a (1, 3, H, W) float32 RGB tensor in [0, 1]."""
    if img_bgr.ndim == 2:
        img_bgr = cv2.cvtColor(img_bgr, cv2.COLOR_GRAY2BGR)
    rgb = cv2.cvtColor(img_bgr, cv2.COLOR_BGR2RGB)
    return np.ascontiguousarray(rgb.transpose(2, 0, 1)[None], dtype=np.float32) * np.float32(1 / 255)
