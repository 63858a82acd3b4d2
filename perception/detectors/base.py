"""What every detector plugin returns and promises.

A detector is anything with ``names`` (its class names, indexed by ``class_id``) and
``detect(image) -> list[Detection]``; boxes are ``(x, y, w, h)`` in pixels of the image passed
in. Plugins also keep ``last_timings_ms`` (preprocess, inference, postprocess of the last call)
so the evaluation can report latency without timing code of its own.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from perception.images import checked_image


class DetectorError(ValueError):
    """A detector cannot start (bad model, bad config) or was given an input it cannot use."""


@dataclass(frozen=True)
class Detection:
    box: tuple[float, float, float, float]  # x, y, w, h pixels in the original image
    score: float
    class_id: int
    label: str
    source: str = "detector"

    @property
    def xyxy(self) -> tuple[float, float, float, float]:
        x, y, w, h = self.box
        return (x, y, x + w, y + h)

    @property
    def center(self) -> tuple[float, float]:
        x, y, w, h = self.box
        return (x + w / 2, y + h / 2)

    @property
    def area(self) -> float:
        return self.box[2] * self.box[3]

    @classmethod
    def from_xyxy(cls, xyxy, score: float, class_id: int, label: str, source: str = "detector") -> Detection:
        x1, y1, x2, y2 = (float(v) for v in xyxy)
        return cls((x1, y1, x2 - x1, y2 - y1), float(score), int(class_id), label, source)


@runtime_checkable
class Detector(Protocol):
    names: tuple[str, ...]

    def detect(self, image: np.ndarray) -> list[Detection]: ...


def check_frame(image: object, who: str = "detector") -> np.ndarray:
    """The frame as a uint8 HxW (grey) or HxWx3 (BGR) array; a clear DetectorError otherwise.

    An HxWx1 array is taken as grey and returned as HxW.
    """
    return checked_image(image, who, DetectorError)


def check_fraction(name: str, value: Any) -> float:
    """A detector option that must be a number in [0, 1] (thresholds), refused by name otherwise."""
    if isinstance(value, bool) or not isinstance(value, int | float) or not 0.0 <= value <= 1.0:
        raise DetectorError(f"{name} must be a number in [0, 1] (got {value!r})")
    return float(value)


def check_positive_int(name: str, value: Any) -> int:
    """A detector option that must be a positive integer (threads, counts), refused by name otherwise."""
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise DetectorError(f"{name} must be a positive integer (got {value!r})")
    return value
