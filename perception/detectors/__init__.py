"""Detector plugins: pick one by name with :func:`create_detector` (see ``registry.DETECTORS``)."""

from perception.detectors.base import Detection, Detector, DetectorError
from perception.detectors.registry import DETECTORS, create_detector

__all__ = ["DETECTORS", "Detection", "Detector", "DetectorError", "create_detector"]
