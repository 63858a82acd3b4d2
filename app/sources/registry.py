"""Camera source plugins by name (a rig camera's ``kind``). Adding one is one module and one line in
:data:`SOURCES`; modules are imported only when their source is created."""

from __future__ import annotations

from typing import Any

from app.sources.base import CameraSource, SourceError
from perception.plugins import build_plugin, plugin_class, signature_options

SOURCES: dict[str, str] = {
    "video": "app.sources.video:VideoSource",
    "images": "app.sources.images:ImagesSource",
    "stereo_sbs": "app.sources.stereo_sbs:StereoSideBySide",
    "stereo_pair": "app.sources.stereo_pair:StereoPair",
    "thermal_y16": "app.sources.thermal_y16:ThermalY16Source",
    "rgbd": "app.sources.rgbd:RgbdSource",
    "ros2_image": "app.sources.ros2_image:Ros2ImageSource",
}

# every plugin takes these from the rig (link: the rig's ROS 2 node, for ros2_image); the rest of its
# keyword arguments are its own [[cameras]] keys
COMMON = ("camera", "source", "rate_hz", "link")


def source_class(kind: str) -> type:
    return plugin_class(SOURCES, kind, "camera kind", SourceError)


def source_options(kind: str) -> dict[str, Any]:
    """The [[cameras]] keys of this kind beyond the rig's own, with their defaults."""
    return {k: v for k, v in signature_options(source_class(kind)).items() if k not in COMMON}


def create_source(kind: str, **config: Any) -> CameraSource:
    return build_plugin(source_class(kind), "camera kind", kind, config, SourceError)
