"""Rich 2-D maps (after Haider): occupancy grid, temperature layer, objects layer, and their files.

The pieces, each usable alone: :class:`OccupancyGrid` (log-odds along laser beams, queries for the
mission: ``is_free``, ``occupied_along``, ``nearest_free``), :class:`TemperatureLayer` with the
camera's :class:`Radiometry` and :class:`CameraLaserExtrinsics`, :class:`ObjectsLayer` (detections
merged per object, the target's last known position), :class:`ScanMatcher`, and :class:`Mapper`,
which runs them on a robot's frame stream with the localisation filter's poses.
"""

from perception.mapping.grid import FREE, OCCUPIED, UNKNOWN, GridConfig, OccupancyGrid, beam_ends
from perception.mapping.mapper import Mapper, MapperConfig
from perception.mapping.metrics import MapAccuracy, map_accuracy
from perception.mapping.objects import TARGET_LAST_KNOWN, MapObject, ObjectsLayer
from perception.mapping.scan_match import ScanMatchConfig, ScanMatcher
from perception.mapping.temperature import CameraLaserExtrinsics, Radiometry, TemperatureLayer, surface_temperatures

__all__ = [
    "FREE", "OCCUPIED", "UNKNOWN", "TARGET_LAST_KNOWN", "CameraLaserExtrinsics", "GridConfig", "MapAccuracy",
    "MapObject", "Mapper", "MapperConfig", "ObjectsLayer", "OccupancyGrid", "Radiometry", "ScanMatchConfig",
    "ScanMatcher", "TemperatureLayer", "beam_ends", "map_accuracy", "surface_temperatures",
]
