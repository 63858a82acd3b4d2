"""The rich map's three layers as rerun entities, for a live recording (call it every few seconds of a run).

Under ``entity`` (default ``world/map``):

- ``occupancy``: the map_server image (grey: occupied 0, unknown 205, free 254), top row = largest y;
- ``temperature``: the highest temperature per cell as an RGBA image on the same pixels (inferno colours
  over ``temp_range_c``, transparent where never seen), drawn over the occupancy;
- ``objects``: ``Points2D`` on those pixels with labels ("person 0.91", "hot spot 75 C", ...), and
  ``objects_world``: the same as ``Points3D`` in world metres (z = 0) for a 3-D view;
- ``info``: ``AnyValues`` with the grid's resolution and origin, to map pixels back to metres.

Pixel ``(u, v)`` of the images is world ``(origin_x + (u + 0.5) r, origin_y + (rows - v - 0.5) r)``.
"""

from __future__ import annotations

import cv2
import numpy as np
import rerun as rr

from perception.mapping.grid import OccupancyGrid
from perception.mapping.io import occupancy_image
from perception.mapping.objects import TARGET_LAST_KNOWN, ObjectsLayer
from perception.mapping.temperature import TemperatureLayer

COLOURS_RGB = {"person": (40, 160, 40), "robot": (30, 90, 200), "hot_spot": (220, 30, 30),
               TARGET_LAST_KNOWN: (190, 40, 190)}


def temperature_rgba(layer: TemperatureLayer, temp_range_c: tuple[float, float] = (20.0, 80.0)) -> np.ndarray:
    """RGBA (rows, cols, 4) uint8, top row = largest y, alpha 0 where the layer has no temperature."""
    t = layer.highest[::-1]
    lo, hi = temp_range_c
    idx = np.clip(np.rint((np.nan_to_num(t, nan=lo) - lo) / (hi - lo) * 255), 0, 255).astype(np.uint8)
    rgb = cv2.cvtColor(cv2.applyColorMap(idx, cv2.COLORMAP_INFERNO), cv2.COLOR_BGR2RGB)
    alpha = np.where(np.isfinite(t), 255, 0).astype(np.uint8)
    return np.ascontiguousarray(np.dstack([rgb, alpha]))


def object_label(o) -> str:
    if o.label == "hot_spot" and o.temperature_c is not None:
        return f"hot spot {o.temperature_c:.0f} C"
    if o.key is not None:
        return o.label.replace("_", " ")
    return f"{o.label} {o.confidence:.2f}"


def log_map_layers(rec: rr.RecordingStream, grid: OccupancyGrid, temperature: TemperatureLayer | None,
                   objects: ObjectsLayer | None, entity: str = "world/map", min_count: int = 1,
                   temp_range_c: tuple[float, float] = (20.0, 80.0)) -> None:
    """Log the occupancy grid, the temperature layer and the objects under ``entity`` on ``rec``'s current time."""
    rows, _ = grid.shape
    rec.log(f"{entity}/occupancy", rr.Image(occupancy_image(grid), draw_order=0.0))
    if temperature is not None:
        rec.log(f"{entity}/temperature", rr.Image(temperature_rgba(temperature, temp_range_c), draw_order=1.0))
    cfg = grid.config
    rec.log(f"{entity}/info", rr.AnyValues(resolution_m=float(cfg.resolution_m), origin_x_m=float(cfg.origin_m[0]),
                                           origin_y_m=float(cfg.origin_m[1]), rows=int(rows),
                                           cols=int(grid.shape[1])))
    if objects is None:
        return
    shown = [o for o in sorted(objects.objects, key=lambda o: o.id) if o.key is not None or o.count >= min_count]
    if not shown:
        rec.log(f"{entity}/objects", rr.Clear(recursive=False))
        rec.log(f"{entity}/objects_world", rr.Clear(recursive=False))
        return
    xy = np.array([o.xy for o in shown], dtype=np.float64)
    cells = grid.to_cell_f(xy)
    px = np.stack([cells[:, 0] - 0.5, rows - cells[:, 1] - 0.5], axis=1)
    labels = [object_label(o) for o in shown]
    colours = [COLOURS_RGB.get(o.label, (128, 128, 128)) for o in shown]
    rec.log(f"{entity}/objects", rr.Points2D(px, labels=labels, colors=colours, radii=4.0, show_labels=True,
                                             draw_order=2.0))
    rec.log(f"{entity}/objects_world", rr.Points3D(np.c_[xy, np.zeros(len(xy))], labels=labels, colors=colours,
                                                   radii=0.15))
