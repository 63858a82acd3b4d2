"""Ranging sources by name. Adding one is one module and one line in :data:`RANGING_SOURCES`."""

from __future__ import annotations

from typing import Any

from perception.plugins import build_plugin, plugin_class, signature_options
from perception.ranging.base import RangingError, RangingSource

RANGING_SOURCES: dict[str, str] = {
    "depth_image": "perception.ranging.depth_image:DepthImageRanging",
    "thermal_stereo": "perception.ranging.thermal_stereo:ThermalStereoRanging",
    "bearing": "perception.ranging.bearing:BearingOnly",
}


def ranging_options(name: str) -> dict[str, Any]:
    """Config keys ``name`` accepts, with their defaults."""
    return signature_options(plugin_class(RANGING_SOURCES, name, "ranging source", RangingError))


def create_ranging(name: str, **config: Any) -> RangingSource:
    """Build the ranging source ``name``; unknown names and unknown keys are refused by name."""
    cls = plugin_class(RANGING_SOURCES, name, "ranging source", RangingError)
    return build_plugin(cls, "ranging source", name, config, RangingError)
