"""Depth plugins by name. Adding one is one module and one line in :data:`DEPTH_SOURCES`."""

from __future__ import annotations

from typing import Any

from perception.depth.base import DepthError, DepthSource
from perception.plugins import build_plugin, plugin_class, signature_options

DEPTH_SOURCES: dict[str, str] = {
    "stereo_sgbm": "perception.depth.stereo_sgbm:StereoSgbmDepth",
    "rgbd": "perception.depth.rgbd:RgbdDepth",
}


def depth_options(name: str) -> dict[str, Any]:
    """Config keys ``name`` accepts, with their defaults (``inspect.Parameter.empty`` when required)."""
    return signature_options(plugin_class(DEPTH_SOURCES, name, "depth source", DepthError))


def create_depth(name: str, **config: Any) -> DepthSource:
    """Build the depth source ``name``; unknown names and unknown or missing keys are refused by name."""
    cls = plugin_class(DEPTH_SOURCES, name, "depth source", DepthError)
    return build_plugin(cls, "depth source", name, config, DepthError)
