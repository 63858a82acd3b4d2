"""Detector plugins by name. Adding one is one module and one line in :data:`DETECTORS`.

Modules are imported only when their plugin is created, so choosing ``thermal_blob`` never loads
onnxruntime.
"""

from __future__ import annotations

import inspect
from typing import Any

from perception.detectors.base import Detector, DetectorError
from perception.plugins import plugin_class, refuse_unknown_keys

DETECTORS: dict[str, str] = {
    "yolo_onnx": "perception.detectors.yolo_onnx:YoloOnnxDetector",
    "thermal_blob": "perception.detectors.thermal_blob:ThermalBlobDetector",
}


def detector_class(name: str) -> type:
    """The class registered as ``name``; DetectorError listing the known names otherwise."""
    return plugin_class(DETECTORS, name, "detector", DetectorError)


def detector_options(name: str) -> dict[str, Any]:
    """Config keys ``name`` accepts, with their defaults (``inspect.Parameter.empty`` when required)."""
    params = inspect.signature(detector_class(name)).parameters
    return {k: p.default for k, p in params.items()
            if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)}


def create_detector(name: str, **config: Any) -> Detector:
    """Build the plugin ``name`` from its config; unknown names and unknown or missing keys are refused."""
    cls = detector_class(name)
    options = detector_options(name)
    refuse_unknown_keys("detector", name, config, options, DetectorError)
    missing = [k for k, d in options.items() if d is inspect.Parameter.empty and k not in config]
    if missing:
        raise DetectorError(f"detector {name!r}: missing required config key(s) {', '.join(missing)}")
    return cls(**config)
