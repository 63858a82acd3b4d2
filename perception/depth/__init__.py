"""Dense depth plugins: pick one by name with :func:`create_depth` (see ``registry.DEPTH_SOURCES``)."""

from perception.depth.base import DepthError, DepthMap, DepthSource
from perception.depth.registry import DEPTH_SOURCES, create_depth

__all__ = ["DEPTH_SOURCES", "DepthError", "DepthMap", "DepthSource", "create_depth"]
