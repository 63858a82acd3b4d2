"""A rerun recording of a mapping run: the map layers as they grow, the robot's path and its thermal view."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import rerun as rr
import rerun.blueprint as rrb

from app.viz.map_layers import log_map_layers

ENTITY = "world/map"


class MapRecording:
    """``on_tick`` hook of :func:`app.map_command.build_map`; layers every ``layers_every`` ticks."""

    def __init__(self, path: Path, scenario: Any, layers_every: int = 10, image_every: int = 5) -> None:
        if Path(path).suffix != ".rrd":
            raise ValueError(f"recording file {path} must end in .rrd")
        self.rec = rr.RecordingStream("target-tracker-map")
        blueprint = rrb.Blueprint(rrb.Horizontal(
            rrb.Spatial2DView(origin=ENTITY, name="map: occupancy, temperature, objects"),
            rrb.Vertical(rrb.Spatial2DView(origin="robot/thermal", name="thermal camera"),
                         rrb.Spatial3DView(origin="world", name="world"))), collapse_panels=True)
        self.rec.save(str(path), default_blueprint=blueprint)
        self.layers_every, self.image_every = layers_every, image_every
        self.path: list[list[float]] = []

    def __call__(self, k: int, bundle: Any, mapper: Any, pose: Any) -> None:
        rec = self.rec
        rec.set_time("tick", sequence=k)
        rec.set_time("sim_time", duration=float(bundle.t))
        self.path.append([float(pose[0]), float(pose[1]), 0.05])
        rec.log("world/robot", rr.Points3D([self.path[-1]], radii=0.15, colors=[(0, 120, 255)]))
        if k % self.layers_every == 0:
            log_map_layers(rec, mapper.grid, mapper.temperature, mapper.objects, entity=ENTITY)
            rec.log("world/robot_path", rr.LineStrips3D([self.path], colors=[(0, 120, 255)]))
        image = bundle.images.get("thermal")
        if image is not None and k % self.image_every == 0:
            ok, jpg = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 80])
            if ok:
                rec.log("robot/thermal", rr.EncodedImage(contents=jpg.tobytes(), media_type="image/jpeg"))

    def close(self) -> None:
        self.rec.flush()
        self.rec.disconnect()
