"""Where the rerun recording puts things, and the default layout sent with it.

One module owns the entity paths so the recorder (``app/rerun_recorder.py``) and the blueprint
cannot drift apart. Opening a recording shows, without arranging anything: each robot's cameras
with the boxes, the world from above and in 3-D, the behaviour tree as a graph, plots of scores,
errors and timing, and the text log. Everything in the world is in metres, z up.

The "from above" view is a 3-D view with its eye straight above the room: rerun's 2-D views put
y downwards (image convention), which would mirror the room, and a second copy of the world in
2-D primitives would cost time on every tick.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import rerun.blueprint as rrb

WORLD = "world"
TARGET_TRUTH = "world/target/truth"
TARGET_PATH = "world/target/path"
OTHERS = "world/others"
FLEET = "world/fleet"
FLEET_ESTIMATE = "world/fleet/estimate"
FLEET_RAYS = "world/fleet/rays"
ROOM = "world/room"


def robot_world(robot: str) -> str:
    """World-frame things of one robot: pose arrows, paths, its target estimate."""
    return f"world/robots/{robot}"


def body(robot: str) -> str:
    """The robot's body frame (a Transform3D each tick); cameras and free space hang below it."""
    return f"world/robots/{robot}/body"


def pinhole_camera(robot: str, camera: str) -> str:
    """A perspective camera, under the body so its image shows in the 3-D view as a frustum."""
    return f"{body(robot)}/{camera}"


def flat_camera(robot: str, camera: str) -> str:
    """A camera with no pinhole model (the omnidirectional ring image): shown in 2-D only."""
    return f"robots/{robot}/cameras/{camera}"


def depth(robot: str) -> str:
    return f"robots/{robot}/depth"


def tree(robot: str) -> str:
    return f"robots/{robot}/tree"


def robot_map(robot: str) -> str:
    """The robot's map layers (occupancy image, objects) as a 2-D view; occupied cells also go in the world."""
    return f"robots/{robot}/map"


def tree_text(robot: str) -> str:
    return f"robots/{robot}/tree_text"


def blackboard(robot: str) -> str:
    return f"robots/{robot}/blackboard"


def log(robot: str) -> str:
    return f"robots/{robot}/log"


def metrics(robot: str) -> str:
    """Scores and errors against ground truth (pHash distance, IoU, estimate error)."""
    return f"robots/{robot}/metrics"


def timing(robot: str) -> str:
    """Loop rate, tree tick and per-stage latency, and what the recorder itself cost."""
    return f"robots/{robot}/timing"


@dataclass(frozen=True)
class RobotLayout:
    """What one robot records: its cameras (pinhole or not) and whether depth is logged."""

    name: str
    pinhole_cameras: tuple[str, ...]
    flat_cameras: tuple[str, ...] = ()
    has_depth: bool = False


def camera_origin(robot: str, camera: str, layout: RobotLayout) -> str:
    return pinhole_camera(robot, camera) if camera in layout.pinhole_cameras else flat_camera(robot, camera)


def default_blueprint(robots: Sequence[RobotLayout], room_size_m: tuple[float, float],
                      tracking_cameras: Mapping[str, str] | None = None) -> rrb.Blueprint:
    """Cameras on the left, the world in the middle over the plots, the tree and the log on the right.

    ``tracking_cameras`` (robot -> camera) puts the camera the tree tracks with first.
    """
    tracking_cameras = tracking_cameras or {}
    sx, sy = room_size_m
    camera_views: list[rrb.View] = []
    for r in robots:
        cams = list(r.pinhole_cameras) + list(r.flat_cameras)
        first = tracking_cameras.get(r.name)
        if first in cams:
            cams.remove(first)
            cams.insert(0, first)
        for cam in cams:
            camera_views.append(rrb.Spatial2DView(origin=camera_origin(r.name, cam, r), name=f"{r.name}: {cam}"))
        if r.has_depth:
            camera_views.append(rrb.Spatial2DView(origin=depth(r.name), name=f"{r.name}: depth"))
    # the frustum images would cover the map seen from above: leave the cameras out of that view
    hide_cams = [f"- {pinhole_camera(r.name, c)}/**" for r in robots for c in r.pinhole_cameras]
    top_down = rrb.Spatial3DView(
        origin=WORLD, name="world from above", contents=[f"+ {WORLD}/**", *hide_cams],
        eye_controls=rrb.EyeControls3D(position=(sx / 2, sy / 2 - 0.01, 1.3 * max(sx, sy) + 2.0),
                                       look_target=(sx / 2, sy / 2, 0.0), eye_up=(0.0, 1.0, 0.0)))
    world_3d = rrb.Spatial3DView(origin=WORLD, name="world 3-D")
    maps = [rrb.Spatial2DView(origin=robot_map(r.name), name=f"{r.name}: map") for r in robots]
    plots = rrb.Tabs(
        rrb.TimeSeriesView(origin="robots", contents=[f"+ {metrics(r.name)}/**" for r in robots],
                           name="scores and errors"),
        rrb.TimeSeriesView(origin="robots", contents=[f"+ {timing(r.name)}/**" for r in robots], name="timing"),
    )
    trees = rrb.Tabs(*[rrb.GraphView(origin=tree(r.name), name=f"{r.name}: tree") for r in robots])
    texts = rrb.Tabs(
        *[rrb.TextDocumentView(origin=tree_text(r.name), name=f"{r.name}: tree text") for r in robots],
        *[rrb.TextDocumentView(origin=blackboard(r.name), name=f"{r.name}: blackboard") for r in robots],
    )
    text_log = rrb.TextLogView(origin="robots", contents=[f"+ {log(r.name)}" for r in robots], name="log")
    cameras = rrb.Grid(*camera_views, grid_columns=1 if len(camera_views) <= 3 else 2, name="cameras")
    return rrb.Blueprint(
        rrb.Horizontal(
            cameras,
            rrb.Vertical(rrb.Tabs(top_down, world_3d, *maps), plots, row_shares=[3, 2]),
            rrb.Vertical(trees, rrb.Tabs(text_log, texts), row_shares=[3, 2]),
            column_shares=[1.0, 1.4, 1.4],
        ),
        collapse_panels=False,
    )
