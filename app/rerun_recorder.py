"""The rerun recording of a mission run (``run --record FILE.rrd`` / ``--serve``): what the robots saw and why
the tree did what it did, on one timeline.

:class:`RerunRecorder` is a mission observer (``app.mission_loop.MissionObserver``): it reads the trace lines,
the frame bundles and each robot's blackboard and never writes anything the robots read, so a run with
a recording makes the same decisions as one without. Entity paths and the default blueprint are in
``app/rerun_blueprint.py``, the tree and blackboard views in ``app/rerun_tree.py``.

Why it is cheap (figures from ``bench/bench_recording.py``): each ``RecordingStream.log`` call costs
50-350 us of Python, and a dozen per robot per tick would cost more than the tree itself. So every
per-tick entity is buffered as rows and sent with one ``send_columns`` call per entity every
``flush_every`` ticks (a viewer sees the data that much later) by a worker thread, so the tick loop
never stalls on a send; what never changes on an entity (colours, radii, node ids) is logged once as
static data. The same worker JPEG-encodes the camera images with OpenCV (``cv2.imencode`` releases
the GIL; 0.7 ms for 640x480 where rerun's own ``Image.compress`` takes about 5 ms), and only every
``image_every`` ticks; depth is a 160x120 preview
every ``depth_every`` ticks. Boxes, poses, estimates and the tree are recorded every tick, so between
two images the boxes move over the last image shown.

Rows with no instances (no box this tick) clear what the entity showed, as rerun's latest-at
semantics would otherwise keep the last box on screen.
"""

from __future__ import annotations

import contextlib
import math
import re
import time
from collections import deque
from collections.abc import Callable, Mapping
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import py_trees
import rerun as rr

from app import rerun_blueprint as bp
from app.record_options import RecorderError
from app.rerun_tree import (
    TreeLayout,
    blackboard_activity,
    blackboard_markdown,
    node_rows,
    text_tree,
    tree_layout,
)
from app.tree_log import apply_changes, status_map
from perception.frames import CameraInfo, FrameBundle
from perception.target_state import REACQUIRING, TRACKING, UNSEEN_STATES

DEFAULT_GRPC_PORT = 9876
SOURCE_COLOURS = {"detector": (255, 165, 0), "tracker": (40, 220, 40), "reinit": (255, 0, 255)}
TRUTH_COLOUR = (255, 255, 255)
ROBOT_COLOURS = ((30, 144, 255), (255, 140, 0), (50, 205, 50), (186, 85, 211), (0, 206, 209), (220, 20, 60))
TARGET_COLOUR = (255, 215, 0)
FLEET_COLOUR = (255, 0, 255)
RAY_LENGTH_M = 8.0
MAX_OBSTACLE_POINTS = 200
MAX_PENDING = 4  # hand-overs to the worker before the tick loop waits for it
RDF_TO_FLU = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # camera axes in the body frame
_URL = re.compile(r"^rerun(\+https?)?://[A-Za-z0-9.\-\[\]:]+(:\d{1,5})?(/\S*)?$")
_HOST_PORT = re.compile(r"^[A-Za-z0-9.\-]+:\d{1,5}$")


@dataclass(frozen=True)
class RecorderOptions:
    """Where the recording goes and how much goes into it.

    ``serve``: None records to ``path`` only; "" serves a gRPC endpoint on ``grpc_port`` that viewers
    connect to (``rerun --connect rerun+http://HOST:PORT/proxy``); any other string is the address of a
    viewer to stream to (``HOST:PORT`` or a ``rerun+http://`` URL). ``path`` and ``serve`` combine.
    """

    path: Path | None = None
    serve: str | None = None
    image_format: str = "jpeg"  # "jpeg" | "raw"
    jpeg_quality: int = 75
    image_every: int = 2  # camera images (and the free space) every N ticks
    depth: bool = True
    depth_every: int = 6
    depth_downscale: int = 4  # 160x120 from 640x480: a preview of what stereo saw, 38 kB a frame
    path_every: int = 15  # the paths as whole line strips every N ticks
    map_every: int = 45  # each robot's occupancy grid and objects layer every N ticks (live map layers)
    flush_every: int = 15  # buffered rows are sent every N ticks (1 s at 15 Hz)
    grpc_port: int = DEFAULT_GRPC_PORT
    application_id: str = "target-tracker"

    def __post_init__(self) -> None:
        if self.path is None and self.serve is None:
            raise RecorderError("the recorder needs a file (--record FILE.rrd) or a viewer (--serve [ADDR])")
        if self.path is not None and Path(self.path).suffix != ".rrd":
            raise RecorderError(f"recording file {self.path} must end in .rrd")
        if self.image_format not in ("jpeg", "raw"):
            raise RecorderError(f"image format must be jpeg or raw, not {self.image_format!r}")
        if not 1 <= self.jpeg_quality <= 100:
            raise RecorderError(f"JPEG quality must be 1-100, not {self.jpeg_quality}")
        for name in ("image_every", "depth_every", "depth_downscale", "path_every", "flush_every", "map_every"):
            if getattr(self, name) < 1:
                raise RecorderError(f"{name} must be at least 1, not {getattr(self, name)}")
        if not 1 <= self.grpc_port <= 65535:
            raise RecorderError(f"gRPC port must be 1-65535, not {self.grpc_port}")
        if self.serve:
            viewer_url(self.serve)


def viewer_url(address: str) -> str:
    """A viewer address as rerun's gRPC URL: ``HOST:PORT`` becomes ``rerun+http://HOST:PORT/proxy``."""
    a = address.strip()
    if _HOST_PORT.match(a):
        a = f"rerun+http://{a}/proxy"
    if not _URL.match(a):
        raise RecorderError(f"bad viewer address {address!r}: give HOST:PORT or rerun+http://HOST:PORT/proxy")
    return a


class _Rows:
    """Rows of one archetype on one entity, sent as columns: one ``send_columns`` per flush.

    Every ``add`` passes the same fields, each one chunk (a numpy array or a list) with one value per
    instance (``n`` of them; 0 shows nothing at that time). Values may be futures (images being encoded).
    Fields that never change (colours, radii) are logged once as static data instead (``style``).
    """

    def __init__(self, archetype: Any) -> None:
        self.archetype = archetype
        self.ticks: list[int] = []
        self.times: list[float] = []
        self.lengths: list[int] = []
        self.fields: dict[str, list[Any]] = {}
        self.shown = False  # something was sent: an all-empty flush must clear it

    def add(self, tick: int, t: float, n: int, **fields: Any) -> None:
        self.ticks.append(tick)
        self.times.append(t)
        self.lengths.append(n)
        for k, v in fields.items():
            self.fields.setdefault(k, []).append(v)

    def take(self) -> tuple[list[int], list[float], list[int], dict[str, list[Any]]] | None:
        """The rows gathered since the last take (None if there are none); the buffer starts afresh."""
        if not self.ticks:
            return None
        out = (self.ticks, self.times, self.lengths, self.fields)
        self.ticks, self.times, self.lengths, self.fields = [], [], [], {}
        return out

    def send(self, rec: rr.RecordingStream, path: str,
             rows: tuple[list[int], list[float], list[int], dict[str, list[Any]]]) -> None:
        """Send taken rows (on the recorder's worker thread: rerun's time context is per thread)."""
        ticks, times, lengths, fields = rows
        if sum(lengths) == 0:
            if self.shown:
                rec.set_time("tick", sequence=ticks[0])
                rec.set_time("sim_time", duration=times[0])
                rec.log(path, rr.Clear(recursive=False))
                self.shown = False
            return
        rec.send_columns(path, indexes=[rr.TimeColumn("tick", sequence=ticks),
                                        rr.TimeColumn("sim_time", duration=times)],
                         columns=self.archetype.columns(**{k: _concat(v) for k, v in fields.items()}
                                                        ).partition(lengths))
        self.shown = lengths[-1] > 0


def _concat(chunks: list[Any]) -> Any:
    if all(isinstance(c, np.ndarray) for c in chunks):
        return np.concatenate(chunks)
    return [x.result() if isinstance(x, Future) else x for c in chunks for x in c]


def rgba(colour: tuple[int, int, int]) -> int:
    """An RGB colour packed as rerun's 0xRRGGBBAA (opaque): the fastest form to send."""
    r, g, b = colour
    return (int(r) << 24) | (int(g) << 16) | (int(b) << 8) | 0xFF


def _colours(colours: list[tuple[int, int, int]]) -> np.ndarray:
    return np.array([rgba(c) for c in colours], dtype=np.uint32)


_NO_XYZ = np.zeros((0, 3), np.float32)


@dataclass
class _RobotState:
    """What the recorder keeps between ticks for one robot."""

    colour: tuple[int, int, int]
    camera: str  # the camera the tree tracks with: the boxes go on it
    layout: TreeLayout
    tree_state: dict[str, dict[str, str]] = field(default_factory=dict)
    path_est: list[list[float]] = field(default_factory=list)
    path_gt: list[list[float]] = field(default_factory=list)
    mode: str | None = None
    status: str | None = None
    tree_status: str | None = None
    assignment: str | None = None
    collision: bool = False
    skipped: int = 0


class RerunRecorder:
    """Records a mission run to an .rrd file and/or streams it to a viewer; see the module docstring."""

    def __init__(self, options: RecorderOptions) -> None:
        self.options = options
        self.rec = rr.RecordingStream(options.application_id)
        self.url: str | None = None  # where viewers connect (serving) or where the stream goes
        self.cost_ms: list[float] = []  # the recorder's own time per tick, flushes included
        self._robots: dict[str, _RobotState] = {}
        self._pinholes: dict[str, set[str]] = {}
        self._rows: dict[str, _Rows] = {}
        self._k = 0
        self._last_call: float | None = None
        self._target_path: list[list[float]] = []
        self._last: tuple[int, float] | None = None  # the last tick and its time
        self._owns_stream = False
        self._worker: ThreadPoolExecutor | None = None  # JPEG encoding and sending, in order
        self._pending: deque[Future] = deque()

    # -- the observer interface ------------------------------------------------------------------------------
    def start(self, scenario: Any, runs: Mapping[str, Any], cameras: Mapping[str, Mapping[str, CameraInfo]]) -> None:
        layouts = []
        for i, (name, run) in enumerate(runs.items()):
            cams = cameras.get(name, {})
            pin = tuple(c for c, info in cams.items() if info.model == "pinhole")
            flat = tuple(c for c, info in cams.items() if info.model != "pinhole")
            self._pinholes[name] = set(pin)
            layouts.append(bp.RobotLayout(name, pin, flat, self.options.depth and any(
                info.has_depth for info in cams.values())))
            self._robots[name] = _RobotState(ROBOT_COLOURS[i % len(ROBOT_COLOURS)], run.ctx.camera.name,
                                             tree_layout(run.tree.root))
        # on a real robot there is no simulated world: the map view gets a 10 m square around the origin
        size = (10.0, 10.0) if scenario is None else tuple(scenario.world.size_m)
        blueprint = bp.default_blueprint(layouts, size,
                                         {n: s.camera for n, s in self._robots.items()})
        self._open_sinks(blueprint)
        if py_trees.blackboard.Blackboard.activity_stream is None:
            py_trees.blackboard.Blackboard.enable_activity_stream(maximum_size=100_000)
            self._owns_stream = True
        self._worker = ThreadPoolExecutor(max_workers=1, thread_name_prefix="rerun-recorder")
        self._log_static(scenario, cameras)
        if self.options.serve:  # an unreachable viewer shows here, as one line, not at the end
            try:
                self.rec.flush(timeout_sec=5.0)
            except RuntimeError as exc:
                self._shutdown(flush=False)
                raise RecorderError(f"cannot stream to the viewer at {self.url}: {exc}") from exc

    def tick(self, lines: Mapping[str, dict[str, Any]], bundles: Mapping[str, FrameBundle],
             runs: Mapping[str, Any]) -> None:
        t0 = time.perf_counter()
        period_ms = None if self._last_call is None else 1000.0 * (t0 - self._last_call)
        activity = blackboard_activity(set(self._robots))
        first = True
        for name, line in lines.items():
            st = self._robots.get(name)
            if st is None:
                continue
            tick, t = int(line["tick"]), float(line["t"])
            if first:
                self._world_truth(tick, t, line)
                first = False
            self._robot(name, st, tick, t, line, bundles.get(name), runs[name], activity.get(name, {}), period_ms)
            self._events(name, st, tick, t, line, runs[name])
            self._last = (tick, t)
        if self._k % self.options.map_every == 0 and self._last is not None:
            self._maps(runs, *self._last)
        self._k += 1
        if self._k % self.options.flush_every == 0:
            self._flush()
        end = time.perf_counter()
        self.cost_ms.append(1000.0 * (end - t0))
        self._last_call = end

    def _maps(self, runs: Mapping[str, Any], tick: int, t: float) -> None:
        """The map layers (issue: "updated live"): the occupancy image, the objects and, in the world view,
        the occupied cells as points on the floor."""
        from app.viz.map_layers import log_map_layers

        rec = self.rec
        rec.set_time("tick", sequence=tick)
        rec.set_time("sim_time", duration=t)
        for name in self._robots:
            ctx = runs[name].ctx
            grid = getattr(ctx, "world_map", None)
            if grid is None:
                continue
            log_map_layers(rec, grid, None, ctx.map_objects, entity=bp.robot_map(name))
            occ = np.argwhere(grid.log_odds > grid.l_occ_thresh)
            xy = grid.cell_centre(occ[:, ::-1]) if len(occ) else np.zeros((0, 2))
            rec.log(f"{bp.WORLD}/robots/{name}/map", rr.Points3D(np.c_[xy, np.full(len(xy), 0.01)],
                                                                 radii=grid.resolution / 2, colors=[(90, 90, 90)]))

    def close(self, report: Mapping[str, Any]) -> None:
        try:
            if self._last is not None:  # the whole paths at the last tick, so the end shows all of them
                tick, t = self._last
                for name, st in self._robots.items():
                    self._log_paths(name, st, tick, t)
                if self._target_path:
                    self._log_target_path(tick, t)
            self._flush(wait=True)
            summary = {k: report.get(k) for k in ("scenario", "ticks", "rmse_m", "estimate_coverage",
                                                   "reacquisitions", "collisions")}
            self.rec.log("robots/report", rr.TextDocument("\n".join(f"{k}: {v}" for k, v in summary.items())),
                         static=True)
        finally:
            self._shutdown()

    # -- sinks and what never changes --------------------------------------------------------------------------
    def _open_sinks(self, blueprint: Any) -> None:
        o = self.options
        sinks: list[Any] = []
        try:
            if o.path is not None:
                Path(o.path).parent.mkdir(parents=True, exist_ok=True)
                sinks.append(rr.FileSink(str(o.path)))
            if o.serve == "":
                server = rr.GrpcServerSink(port=o.grpc_port)
                sinks.append(server)
                self.url = server.uri
            elif o.serve:
                self.url = viewer_url(o.serve)
                sinks.append(rr.GrpcSink(self.url))
            self.rec.set_sinks(*sinks, default_blueprint=blueprint)
        except (RuntimeError, OSError, ValueError) as exc:
            where = self.url or (f"port {o.grpc_port}" if o.serve == "" else o.path)
            raise RecorderError(f"cannot open the recording ({where}): {exc}") from exc

    def _shutdown(self, flush: bool = True) -> None:
        if self._worker is not None:
            self._worker.shutdown(wait=True)
            self._worker = None
        if self._owns_stream:
            py_trees.blackboard.Blackboard.disable_activity_stream()
            self._owns_stream = False
        if flush:
            with contextlib.suppress(RuntimeError):  # a viewer that went away: the file sink (if any) has it all
                self.rec.flush(timeout_sec=10.0)
        self.rec.disconnect()  # closes the file (writing its footer) and ends the viewer connection or server

    def _log_static(self, scenario: Any, cameras: Mapping[str, Mapping[str, CameraInfo]]) -> None:
        rec = self.rec
        rec.log(bp.WORLD, rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        if scenario is not None:
            self._log_room(scenario.world)
        for name, st in self._robots.items():
            try:
                radius = float(scenario.robot(name).radius_m)
            except (KeyError, AttributeError):
                radius = 0.19
            rec.log(f"{bp.body(name)}/footprint", rr.Cylinders3D(
                lengths=[0.3], radii=[radius], centers=[[0.0, 0.0, 0.15]], colors=[st.colour], labels=[name]),
                static=True)
            for cam, info in cameras.get(name, {}).items():
                if cam not in self._pinholes[name]:
                    continue
                path = bp.pinhole_camera(name, cam)
                rec.log(path, rr.Transform3D(translation=[float(v) for v in info.mount_m],
                                             mat3x3=_rot_z(info.yaw_rad) @ RDF_TO_FLU), static=True)
                rec.log(path, rr.Pinhole(focal_length=[float(info.fx), float(info.fy)],
                                         principal_point=[float(info.cx), float(info.cy)],
                                         width=info.width, height=info.height, camera_xyz=rr.ViewCoordinates.RDF,
                                         image_plane_distance=0.4), static=True)
            rec.log(bp.tree(name), rr.GraphEdges(st.layout.edges, graph_type="directed"), static=True)

    def _log_room(self, w: Any) -> None:
        rec = self.rec
        sx, sy = (float(v) for v in w.size_m)
        h = float(w.wall_height_m)
        floor = [[0.0, 0.0, 0.0], [sx, 0.0, 0.0], [sx, sy, 0.0], [0.0, sy, 0.0], [0.0, 0.0, 0.0]]
        top = [[x, y, h] for x, y, _ in floor]
        posts = [[[x, y, 0.0], [x, y, h]] for x, y, _ in floor[:4]]
        rec.log(f"{bp.ROOM}/walls", rr.LineStrips3D([floor, top, *posts], colors=[(170, 170, 170)], radii=0.01),
                static=True)
        boxes = [o for o in w.obstacles if o.kind == "box"]
        cyls = [o for o in w.obstacles if o.kind == "cylinder"]
        if boxes:
            rec.log(f"{bp.ROOM}/obstacles/boxes", rr.Boxes3D(
                centers=[[o.center_m[0], o.center_m[1], o.size_m[2] / 2] for o in boxes],
                half_sizes=[[o.size_m[0] / 2, o.size_m[1] / 2, o.size_m[2] / 2] for o in boxes],
                rotation_axis_angles=[rr.RotationAxisAngle(axis=[0, 0, 1], degrees=o.yaw_deg) for o in boxes],
                colors=[o.color or (139, 115, 85) for o in boxes], labels=[o.name or "box" for o in boxes],
                fill_mode=rr.components.FillMode.Solid), static=True)
        if cyls:
            rec.log(f"{bp.ROOM}/obstacles/cylinders", rr.Cylinders3D(
                lengths=[o.size_m[1] for o in cyls], radii=[o.size_m[0] for o in cyls],
                centers=[[o.center_m[0], o.center_m[1], o.size_m[1] / 2] for o in cyls],
                colors=[o.color or (112, 128, 144) for o in cyls], labels=[o.name or "cylinder" for o in cyls],
                fill_mode=rr.components.FillMode.Solid), static=True)

    # -- per tick ---------------------------------------------------------------------------------------------

    def _row(self, path: str, archetype: Any, style: Callable[[], Any] | None = None) -> _Rows:
        """The rows of ``path``; on first use its constant fields (``style()``) are logged once, statically."""
        rows = self._rows.get(path)
        if rows is None:
            rows = self._rows[path] = _Rows(archetype)
            if style is not None:
                self.rec.log(path, style(), static=True)
        return rows

    def _flush(self, wait: bool = False) -> None:
        """Hand the rows gathered so far to the worker thread, which converts and sends them, so the tick
        loop never waits for a send; at most MAX_PENDING hand-overs queue up before the loop waits."""
        taken = [(path, rows, batch) for path, rows in self._rows.items() if (batch := rows.take()) is not None]
        if taken:
            if self._worker is None:
                self._send(taken)
            else:
                self._pending.append(self._worker.submit(self._send, taken))
        while self._pending and (wait or len(self._pending) > MAX_PENDING or self._pending[0].done()):
            self._pending.popleft().result()  # a failure on the worker shows here

    def _send(self, taken: list[tuple[str, _Rows, Any]]) -> None:
        for path, rows, batch in taken:
            rows.send(self.rec, path, batch)

    def _world_truth(self, tick: int, t: float, line: dict[str, Any]) -> None:
        gt = line.get("target_gt")
        self._row(bp.TARGET_TRUTH, rr.Points3D, lambda: rr.Points3D.from_fields(
            radii=[0.12], colors=[TARGET_COLOUR], labels=["target (truth)"])).add(
            tick, t, int(gt is not None), positions=_NO_XYZ if gt is None else np.array([[gt[0], gt[1], 0.1]]))
        if gt is not None:
            self._target_path.append([float(gt[0]), float(gt[1]), 0.02])
            if self._k % self.options.path_every == 0:
                self._log_target_path(tick, t)
        others = {k: v for k, v in (line.get("others_gt") or {}).items() if k not in self._robots}
        if others:
            self._row(bp.OTHERS, rr.Points3D, lambda: rr.Points3D.from_fields(
                radii=[0.12], colors=[(200, 200, 200)])).add(
                tick, t, len(others), positions=np.array([[p[0], p[1], 0.1] for p in others.values()]),
                labels=list(others))

    def _log_target_path(self, tick: int, t: float) -> None:
        self._row(bp.TARGET_PATH, rr.LineStrips3D, lambda: rr.LineStrips3D.from_fields(
            colors=[TARGET_COLOUR], radii=[0.015])).add(tick, t, 1, strips=[np.array(self._target_path)])

    def _robot(self, name: str, st: _RobotState, tick: int, t: float, line: dict[str, Any],
               bundle: FrameBundle | None, run: Any, activity: dict[str, Any], period_ms: float | None) -> None:
        o = self.options
        pose, pose_gt = line.get("robot_pose"), line.get("robot_pose_gt")
        where = pose_gt or pose  # the cameras saw from where the robot really was
        if where is not None:
            half = 0.5 * float(where[2])
            self._row(bp.body(name), rr.Transform3D).add(
                tick, t, 1, translation=np.array([[where[0], where[1], 0.0]]),
                quaternion=np.array([[0.0, 0.0, math.sin(half), math.cos(half)]]))
        arrows = [(p, c, lab) for p, c, lab in ((pose, st.colour, f"{name} (estimate)"),
                                                (pose_gt, TRUTH_COLOUR, f"{name} (truth)")) if p is not None]
        self._row(f"{bp.robot_world(name)}/pose", rr.Arrows3D, lambda: rr.Arrows3D.from_fields(radii=[0.02])).add(
            tick, t, len(arrows), origins=np.array([[p[0], p[1], 0.35] for p, _, _ in arrows]).reshape(-1, 3),
            vectors=np.array([[0.45 * math.cos(p[2]), 0.45 * math.sin(p[2]), 0.0] for p, _, _ in arrows]
                             ).reshape(-1, 3),
            colors=_colours([c for _, c, _ in arrows]), labels=[lab for _, _, lab in arrows])
        if pose is not None:
            st.path_est.append([float(pose[0]), float(pose[1]), 0.03])
        if pose_gt is not None:
            st.path_gt.append([float(pose_gt[0]), float(pose_gt[1]), 0.03])
        if self._k % o.path_every == 0:
            self._log_paths(name, st, tick, t)
        self._estimate(name, st, tick, t, line)
        self._fleet(name, tick, t, line)
        cam = bp.pinhole_camera(name, st.camera) if st.camera in self._pinholes[name] else \
            bp.flat_camera(name, st.camera)
        self._boxes(name, cam, tick, t, line)
        if bundle is not None:
            if self._k % o.image_every == 0:
                for c, img in bundle.images.items():
                    path = bp.pinhole_camera(name, c) if c in self._pinholes[name] else bp.flat_camera(name, c)
                    self._image(path, tick, t, img)
                self._free_space(name, tick, t)
            if o.depth and bundle.depth is not None and self._k % o.depth_every == 0:
                d = bundle.depth[::o.depth_downscale, ::o.depth_downscale]
                mm = np.nan_to_num(d * 1000.0, nan=0.0, posinf=0.0, neginf=0.0).clip(0, 65535).astype(np.uint16)
                fmt = rr.components.ImageFormat(width=mm.shape[1], height=mm.shape[0],
                                                channel_datatype=rr.ChannelDatatype.U16)
                self._row(bp.depth(name), rr.DepthImage, lambda: rr.DepthImage.from_fields(meter=1000.0)).add(
                    tick, t, 1, buffer=[mm.tobytes()], format=[fmt])
        self._tree(name, st, tick, t, line, run)
        if activity:
            self._row(bp.blackboard(name), rr.TextDocument, lambda: rr.TextDocument.from_fields(
                media_type="text/markdown")).add(tick, t, 1, text=[blackboard_markdown(name, activity)])
        self._scalars(name, tick, t, line, period_ms)

    def _log_paths(self, name: str, st: _RobotState, tick: int, t: float) -> None:
        strips = [(p, c) for p, c in ((st.path_est, st.colour), (st.path_gt, TRUTH_COLOUR)) if len(p) > 1]
        if strips:
            self._row(f"{bp.robot_world(name)}/path", rr.LineStrips3D, lambda: rr.LineStrips3D.from_fields(
                radii=[0.012])).add(tick, t, len(strips), strips=[np.array(p) for p, _ in strips],
                                    colors=_colours([c for _, c in strips]))

    def _estimate(self, name: str, st: _RobotState, tick: int, t: float, line: dict[str, Any]) -> None:
        est = line.get("target_est")
        cov = line.get("target_cov")
        if est is not None and cov is None:
            stored = _storage(f"/{name}/target/estimate")
            cov = stored[1] if isinstance(stored, tuple) and len(stored) == 2 else None
        self._ellipse(f"{bp.robot_world(name)}/target_estimate", tick, t, est, cov, st.colour,
                      f"{name}: target estimate")
        ray = line.get("target_ray")
        self._rays(f"{bp.robot_world(name)}/ray", tick, t, [ray] if ray else [], st.colour)

    def _fleet(self, name: str, tick: int, t: float, line: dict[str, Any]) -> None:
        base = f"{bp.robot_world(name)}/fleet"
        if "fleet_est" in line:
            self._ellipse(f"{base}/estimate", tick, t, line.get("fleet_est"), line.get("fleet_cov"), FLEET_COLOUR,
                          f"{name}: fused estimate")
        if "fleet_rays" in line:
            self._rays(f"{base}/rays", tick, t, line.get("fleet_rays") or [], FLEET_COLOUR)

    def _ellipse(self, path: str, tick: int, t: float, est: Any, cov: Any, colour: tuple[int, int, int],
                 label: str) -> None:
        """An estimate as a flat ellipsoid with the 2-sigma half-axes of its covariance (a disc without one)."""
        rows = self._row(path, rr.Ellipsoids3D, lambda: rr.Ellipsoids3D.from_fields(
            colors=[colour], labels=[label], fill_mode=rr.components.FillMode.MajorWireframe))
        if est is None:
            rows.add(tick, t, 0, centers=_NO_XYZ, half_sizes=_NO_XYZ, quaternions=np.zeros((0, 4)))
            return
        major, minor, angle = (0.05, 0.05, 0.0) if cov is None else ellipse_axes(cov)
        rows.add(tick, t, 1, centers=np.array([[float(est[0]), float(est[1]), 0.1]]),
                 half_sizes=np.array([[max(major, 0.02), max(minor, 0.02), 0.02]]),
                 quaternions=np.array([[0.0, 0.0, math.sin(angle / 2), math.cos(angle / 2)]]))

    def _rays(self, path: str, tick: int, t: float, rays: list[dict[str, Any]], colour: tuple[int, int, int]
              ) -> None:
        strips, labels = [], []
        for r in rays:
            o, d = r.get("origin"), r.get("direction")
            if o is None or d is None:
                continue
            o3 = np.zeros(3)
            d3 = np.zeros(3)
            o3[:min(3, len(o))] = [float(v) for v in o][:3]
            d3[:min(3, len(d))] = [float(v) for v in d][:3]
            n = float(np.linalg.norm(d3)) or 1.0
            strips.append(np.array([o3, o3 + RAY_LENGTH_M * d3 / n]))
            labels.append(str(r.get("robot", "")))
        self._row(path, rr.LineStrips3D, lambda: rr.LineStrips3D.from_fields(colors=[colour], radii=[0.008])).add(
            tick, t, len(strips), strips=strips, labels=labels)

    def _image(self, path: str, tick: int, t: float, img: np.ndarray) -> None:
        if self.options.image_format == "raw" or self._worker is None:
            fmt = rr.components.ImageFormat(width=img.shape[1], height=img.shape[0],
                                            color_model="BGR" if img.ndim == 3 else "L",
                                            channel_datatype=rr.ChannelDatatype.U8)
            self._row(path, rr.Image).add(tick, t, 1, buffer=[np.ascontiguousarray(img).tobytes()], format=[fmt])
            return
        job = self._worker.submit(_jpeg, img, self.options.jpeg_quality)
        self._row(path, rr.EncodedImage, lambda: rr.EncodedImage.from_fields(media_type="image/jpeg")).add(
            tick, t, 1, blob=[job])

    def _free_space(self, name: str, tick: int, t: float) -> None:
        fs = _storage(f"/{name}/obstacles/free_space")
        if fs is None or not hasattr(fs, "bearings_rad"):
            return
        self._row(f"{bp.body(name)}/free_space", rr.LineStrips3D, lambda: rr.LineStrips3D.from_fields(
            colors=[(40, 200, 40)], radii=[0.01], labels=["free space"])).add(
            tick, t, 1, strips=[free_space_outline(fs)])
        pts = getattr(fs, "points_body", None)
        pts = np.zeros((0, 2)) if pts is None else np.asarray(pts, np.float32).reshape(-1, 2)
        if len(pts) > MAX_OBSTACLE_POINTS:  # evenly thinned: enough to see what blocked the way
            pts = pts[np.linspace(0, len(pts) - 1, MAX_OBSTACLE_POINTS).astype(int)]
        self._row(f"{bp.body(name)}/obstacle_points", rr.Points3D, lambda: rr.Points3D.from_fields(
            colors=[(255, 80, 80)], radii=[0.02])).add(
            tick, t, len(pts), positions=np.column_stack([pts, np.full(len(pts), 0.05, np.float32)]))

    def _boxes(self, name: str, cam: str, tick: int, t: float, line: dict[str, Any]) -> None:
        boxes, colours, labels = [], [], []
        box, src = line.get("target_box"), line.get("target_source")
        if box is not None:
            boxes.append(box)
            colours.append(SOURCE_COLOURS.get(src or "", (255, 255, 0)))
            labels.append(f"target ({src})" if src else "target")
        gt = line.get("target_box_gt")
        if gt is not None:
            boxes.append(gt)
            colours.append(TRUTH_COLOUR)
            labels.append("truth")
        self._row(f"{cam}/target", rr.Boxes2D, lambda: rr.Boxes2D.from_fields(radii=[1.0])).add(
            tick, t, len(boxes), **_xywh(boxes), colors=_colours(colours), labels=labels)
        dets = _storage(f"/{name}/target/detections") or []
        self._row(f"{cam}/detections", rr.Boxes2D, lambda: rr.Boxes2D.from_fields(
            radii=[0.5], colors=[SOURCE_COLOURS["detector"]])).add(
            tick, t, len(dets), **_xywh([d.box for d in dets]), labels=[f"{d.label} {d.score:.2f}" for d in dets])

    def _tree(self, name: str, st: _RobotState, tick: int, t: float, line: dict[str, Any], run: Any) -> None:
        changes = line.get("tree")
        if changes is not None:
            apply_changes(st.tree_state, changes)
        else:  # a trace without the tree field: read the tree's snapshot directly
            st.tree_state = status_map(run.tree.root, run.snapshot.visited)
        labels, colours = node_rows(st.layout, st.tree_state)
        n = len(st.layout.ids)
        self._row(bp.tree(name), rr.GraphNodes, lambda: rr.GraphNodes.from_fields(
            node_ids=st.layout.ids, positions=st.layout.positions, radii=[9.0])).add(
            tick, t, n, colors=_colours(colours), labels=labels)
        self._row(bp.tree_text(name), rr.TextDocument, lambda: rr.TextDocument.from_fields(
            media_type="text/plain")).add(tick, t, 1, text=[text_tree(st.layout, st.tree_state)])

    def _events(self, name: str, st: _RobotState, tick: int, t: float, line: dict[str, Any], run: Any) -> None:
        """Mode changes (INFO) and trouble (WARN: target coasting or lost, collision, skipped frame, tree failure)."""
        events: list[tuple[str, str]] = []
        mode = line.get("mode")
        if mode != st.mode:
            events.append(("INFO", f"mode {st.mode} -> {mode}" if st.mode else f"mode {mode}"))
            st.mode = mode
        status = line.get("target_status")
        if status != st.status:
            if status in UNSEEN_STATES:
                events.append(("WARN", f"target {status}"))
            elif st.status in UNSEEN_STATES and status in (TRACKING, REACQUIRING):
                events.append(("INFO", f"target {status} again"))
            st.status = status
        if line.get("target_source") == "reinit":
            events.append(("INFO", "tracker re-initialised from a detection"))
        collision = bool(line.get("collision"))
        if collision and not st.collision:
            events.append(("WARN", f"collision with {', '.join(line.get('collisions') or ['?'])}"))
        st.collision = collision
        skipped = int(getattr(run.ctx.counters, "skipped_frames", 0))
        if skipped > st.skipped:
            why = next((s["feedback"] for s in st.tree_state.values() if s["feedback"].startswith("skipped")), "")
            events.append(("WARN", f"frame skipped {why}".strip()))
        st.skipped = skipped
        tree_status = line.get("tree_status")
        if tree_status == "FAILURE" and st.tree_status != "FAILURE":
            events.append(("WARN", "the tree failed this tick"))
        st.tree_status = tree_status
        assignment = line.get("fleet_assignment")
        if assignment is not None:
            text = ", ".join(f"{k} -> {v}" for k, v in sorted(assignment.items())) or "none"
            if text != st.assignment:
                events.append(("INFO", f"fleet assignment: {text}"))
                st.assignment = text
        if events:
            self._row(bp.log(name), rr.TextLog).add(tick, t, len(events), text=[f"{name}: {e}" for _, e in events],
                                                    level=[lv for lv, _ in events])

    def _scalars(self, name: str, tick: int, t: float, line: dict[str, Any], period_ms: float | None) -> None:
        m, tm = bp.metrics(name), bp.timing(name)
        values: dict[str, tuple[str, Any]] = {
            f"{m}/hamming": ("pHash distance (bits)", line.get("hamming")),
            f"{m}/iou": ("IoU with the last box", line.get("iou")),
            f"{m}/error_m": ("estimate error (m)", _dist(line.get("target_est"), line.get("target_gt"))),
            f"{m}/pose_error_m": ("pose error (m)", _dist(line.get("robot_pose"), line.get("robot_pose_gt"))),
            f"{tm}/tick_ms": ("tree tick (ms)", line.get("tick_ms")),
            f"{tm}/loop_hz": ("loop rate (Hz)", 1000.0 / period_ms if period_ms else None),
            f"{tm}/recorder_ms": ("recorder, previous tick (ms)", self.cost_ms[-1] if self.cost_ms else None),
        }
        if "fleet_est" in line:
            values[f"{m}/fleet_error_m"] = ("fused estimate error (m)",
                                           _dist(line.get("fleet_est"), line.get("target_gt")))
        for stage, ms in (line.get("stage_ms") or {}).items():
            values[f"{tm}/stage_ms/{stage}"] = (f"{stage} (ms)", ms)
        for path, (label, v) in values.items():
            if v is not None:
                self._row(path, rr.Scalars, lambda label=label: rr.SeriesLines(names=[f"{name}: {label}"])).add(
                    tick, t, 1, scalars=[float(v)])


def _jpeg(img: np.ndarray, quality: int) -> bytes:
    ok, buf = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, quality])
    if not ok:
        raise RecorderError(f"JPEG encoding failed for an image of shape {img.shape}")
    return buf.tobytes()


def _xywh(boxes: list[Any]) -> dict[str, np.ndarray]:
    b = np.asarray(boxes, np.float32).reshape(-1, 4)
    return {"centers": b[:, :2] + b[:, 2:] / 2, "half_sizes": b[:, 2:] / 2}


def _storage(key: str) -> Any:
    return py_trees.blackboard.Blackboard.storage.get(key)


def _rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _dist(a: Any, b: Any) -> float | None:
    if a is None or b is None:
        return None
    return math.hypot(float(a[0]) - float(b[0]), float(a[1]) - float(b[1]))


def ellipse_axes(cov: Any, sigmas: float = 2.0) -> tuple[float, float, float]:
    """Half-axes (major, minor) of the ``sigmas`` ellipse of a 2x2 covariance, and the major axis angle (rad)."""
    c = np.asarray(cov, float)[:2, :2]
    w, v = np.linalg.eigh(0.5 * (c + c.T))
    w = np.clip(w, 0.0, None)
    return float(sigmas * math.sqrt(w[1])), float(sigmas * math.sqrt(w[0])), float(math.atan2(v[1, 1], v[0, 1]))


def free_space_outline(fs: Any) -> np.ndarray:
    """The avoidance's free space in the body frame as one closed outline: from the robot out along each bearing
    sector to its range (the sensing limit where free; pulled in to the robot's radius where unknown)."""
    unknown = fs.unknown if fs.unknown is not None else np.zeros(len(fs.bearings_rad), bool)
    r = np.where(np.isfinite(fs.ranges_m), np.minimum(fs.ranges_m, fs.max_range_m), fs.max_range_m)
    r = np.where(unknown, max(float(fs.robot_radius_m), 0.3), r)
    a = np.stack([fs.bearings_rad - fs.half_width_rad, fs.bearings_rad + fs.half_width_rad], axis=1).ravel()
    rr_ = np.repeat(r, 2)
    pts = np.column_stack([rr_ * np.cos(a), rr_ * np.sin(a), np.full(len(a), 0.05)])
    origin = np.array([[0.0, 0.0, 0.05]])
    return np.vstack([origin, pts, origin]).astype(np.float32)
