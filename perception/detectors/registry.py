"""Detector plugins by name. Adding one is one module and one line in :data:`DETECTORS`.

Modules are imported only when their plugin is created, so choosing ``thermal_blob`` never loads
onnxruntime.
"""

from __future__ import annotations

from typing import Any

from perception.detectors.base import Detector, DetectorError
from perception.plugins import build_plugin, plugin_class, signature_options

DETECTORS: dict[str, str] = {
    "yolo_onnx": "perception.detectors.yolo_onnx:YoloOnnxDetector",
    "thermal_blob": "perception.detectors.thermal_blob:ThermalBlobDetector",
    "cascade": "perception.detectors.cascade:CascadeDetector",
    "blazepose_onnx": "perception.detectors.blazepose:BlazePoseDetector",
}


def detector_class(name: str) -> type:
    """The class registered as ``name``; DetectorError listing the known names otherwise."""
    return plugin_class(DETECTORS, name, "detector", DetectorError)


def detector_options(name: str) -> dict[str, Any]:
    """Config keys ``name`` accepts, with their defaults (``inspect.Parameter.empty`` when required)."""
    return signature_options(detector_class(name))


def create_detector(name: str, **config: Any) -> Detector:
    """Build the plugin ``name`` from its config; unknown names and unknown or missing keys are refused."""
    return build_plugin(detector_class(name), "detector", name, config, DetectorError)
