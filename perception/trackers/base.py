"""What every tracker plugin promises, and the input checks they share.

A tracker follows one box from frame to frame: ``init(frame, box)`` locks it, ``update(frame)``
returns ``(ok, box)`` with ``box`` inside the frame, or ``(False, None)`` when it lost the target
(the tracker reports failure, or the box left the frame). ``reinit(frame, box)`` starts again from
a new box, which is how a caller corrects a tracker that cannot change size (KCF) from a detection
or from depth. Boxes are ``(x, y, w, h)`` float pixels (:data:`perception.frames.Box`).
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import cv2
import numpy as np

from perception.frames import Box
from perception.images import checked_image


class TrackerError(ValueError):
    """A tracker was given a config or an input it cannot use (the message says which and why)."""


@runtime_checkable
class Tracker(Protocol):
    name: str

    def init(self, frame: np.ndarray, box: Box) -> None: ...

    def update(self, frame: np.ndarray) -> tuple[bool, Box | None]: ...

    def reinit(self, frame: np.ndarray, box: Box) -> None: ...


def check_frame(frame: object, who: str = "tracker") -> np.ndarray:
    """The frame as a contiguous uint8 HxWx3 BGR array; grey (HxW or HxWx1) is converted to BGR.

    Anything else (not an array, not uint8, wrong shape, empty) is a TrackerError.
    """
    frame = checked_image(frame, who, TrackerError)
    if frame.ndim == 2:
        return cv2.cvtColor(np.ascontiguousarray(frame), cv2.COLOR_GRAY2BGR)
    return np.ascontiguousarray(frame)


def check_box(box: object, shape: tuple[int, ...], who: str = "tracker") -> tuple[int, int, int, int]:
    """``box`` as whole pixels clipped into a frame of ``shape``; TrackerError when nothing of it is inside.

    The clipped box covers every pixel the float box touches (floor of the corner, ceil of the far edge).
    """
    try:
        x, y, w, h = (float(v) for v in box)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise TrackerError(f"{who}: box must be (x, y, w, h) numbers, got {box!r}") from None
    if not all(math.isfinite(v) for v in (x, y, w, h)):
        raise TrackerError(f"{who}: box has a non-finite value: {box!r}")
    if w <= 0 or h <= 0:
        raise TrackerError(f"{who}: box is empty (w={w:g}, h={h:g}); w and h must be > 0")
    height, width = shape[:2]
    x0, y0 = max(0, math.floor(x)), max(0, math.floor(y))
    x1, y1 = min(width, math.ceil(x + w)), min(height, math.ceil(y + h))
    if x1 - x0 < 1 or y1 - y0 < 1:
        raise TrackerError(f"{who}: box {tuple(box)} lies outside the {width}x{height} frame")  # type: ignore[arg-type]
    return x0, y0, x1 - x0, y1 - y0


def clip_to_frame(box: Box, shape: tuple[int, ...]) -> Box | None:
    """The part of ``box`` inside a frame of ``shape``, or None when its centre is outside the frame.

    A box whose centre left the frame is mostly outside: a tracker reporting it has lost the target.
    """
    x, y, w, h = (float(v) for v in box)
    height, width = shape[:2]
    cx, cy = x + w / 2, y + h / 2
    if w <= 0 or h <= 0 or not (0 <= cx < width and 0 <= cy < height):
        return None
    x0, y0 = max(0.0, x), max(0.0, y)
    x1, y1 = min(float(width), x + w), min(float(height), y + h)
    return (x0, y0, x1 - x0, y1 - y0)


def checked_answer(answer: object, shape: tuple[int, ...]) -> tuple[Box | None, str]:
    """A tracker's ``update`` answer checked against a frame of ``shape``: ``(box, "")`` for a box the loop can use,
    ``(None, "")`` for a reported loss, ``(None, why)`` for an answer that is no box (not ``(ok, box)``, not four
    numbers, NaN or infinite, an empty or negative size, its centre off the image). The last is a broken plugin,
    which the caller counts and takes as a loss: a box like that would steer the robot, or crash the verification.
    """
    try:
        ok, box = answer  # type: ignore[misc]
        if not bool(ok) or box is None:
            return None, ""
    except (TypeError, ValueError):
        return None, f"answer {answer!r:.80} is not (ok, box)"
    try:
        x, y, w, h = (float(v) for v in box)
    except (TypeError, ValueError):
        return None, f"box {box!r:.80} is not (x, y, w, h) numbers"
    if not all(math.isfinite(v) for v in (x, y, w, h)):
        return None, f"box {box!r:.80} has a non-finite value"
    if w <= 0 or h <= 0:
        return None, f"box {box!r:.80} has an empty or negative size"
    if clip_to_frame((x, y, w, h), shape) is None:
        return None, f"box {box!r:.80} lies off the {shape[1]}x{shape[0]} image"
    return (x, y, w, h), ""
