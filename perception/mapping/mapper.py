"""The rich 2-D mapper (after Haider): occupancy grid, temperature layer and objects layer from one robot's stream.

Per tick (``Mapper.update(bundle)``):

1. the localisation filter (:class:`perception.localisation.Localiser`, fed as the mission's Localise
   behaviour feeds it: odometry and IMU predict, marker fixes correct) gives the pose and its covariance;
   never the simulator's truth;
2. optionally scan-to-map matching refines that pose for this scan (:mod:`perception.mapping.scan_match`);
3. the scan's beams update the occupancy grid;
4. with a thermal image: each return gets a temperature (:func:`surface_temperatures`; returns on a
   silhouette edge get none) for the temperature layer; returns at or over ``hot_spot_c`` grouped along
   the scan become ``hot_spot`` objects;
5. every ``detect_every``-th frame of each detection camera (the thermal camera with the thermal
   detector, ``person``; optionally a colour camera with the RGB detector, ``robot``, as the thesis's
   visible-spectrum object camera) the detector runs, and each detection is placed on the
   laser returns it stands on (:meth:`Mapper.place_detection`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from perception.cameras import PinholeCamera, camera_from_info
from perception.frames import CameraInfo, FrameBundle, LaserInfo, LaserScan
from perception.localisation import Localiser, LocaliserConfig
from perception.mapping.grid import GridConfig, OccupancyGrid, beam_ends
from perception.mapping.objects import ObjectsLayer
from perception.mapping.scan_match import MatchResult, ScanMatchConfig, ScanMatcher
from perception.mapping.temperature import (
    CameraLaserExtrinsics,
    Radiometry,
    TemperatureLayer,
    surface_temperatures,
)


@dataclass(frozen=True)
class MapperConfig:
    grid: GridConfig = field(default_factory=GridConfig)
    scan_matching: bool = True
    match: ScanMatchConfig = field(default_factory=ScanMatchConfig)
    localiser: LocaliserConfig = field(default_factory=LocaliserConfig)
    band_m: tuple[float, float] = (0.1, 0.9)  # heights of a return's vertical strip sampled in the thermal image
    band_samples: int = 6
    # a return next to a range jump this large lies on an object's silhouette edge, where the thermal image
    # blurs it with what is behind: it gets no temperature
    edge_jump_m: float = 0.25
    hot_spot_c: float = 45.0  # a return this hot is part of a hot spot
    hot_spot_min_returns: int = 3
    hot_spot_join_m: float = 0.3  # returns closer than this along the scan form one hot spot
    detect_every: int = 3  # run each detector on every n-th frame of its camera
    min_detection_score: float = 0.5
    detector_range_c: tuple[float, float] = (14.0, 44.0)  # radiometric range the thermal detector was trained on
    thermal_labels: tuple[str, ...] = ("person",)
    # people come from the thermal camera (warm, and the RGB model takes textured racks for people now and then)
    rgb_labels: tuple[str, ...] = ("robot",)
    cluster_m: float = 0.35  # returns further apart than this (along the camera axis) are different things
    person_warm_c: float | None = 24.0  # in a thermal image, the returns that place a person must be this warm
    min_cluster_returns: int = 2
    box_core: float = 0.6  # share of a detection box's width (centred) whose returns may place it


@dataclass
class MapperTimings:
    scan_ms: list[float] = field(default_factory=list)  # grid update of one scan
    match_ms: list[float] = field(default_factory=list)
    thermal_ms: list[float] = field(default_factory=list)  # temperatures + layer + hot spots of one thermal frame
    detect_ms: list[float] = field(default_factory=list)  # one detector run and placing its detections


@dataclass
class DetectionView:
    """A camera whose detector's boxes become objects: its model, pose against the laser, and its rules."""

    info: CameraInfo
    camera: PinholeCamera
    extrinsics: CameraLaserExtrinsics
    detector: Any
    labels: tuple[str, ...]
    source: str
    prepare: Any = None  # image -> the image the detector expects (a radiometric remap), or None
    warm_c: float | None = None  # returns that place a detection must be this warm (thermal cameras)
    frames: int = 0


def edge_returns(ranges: np.ndarray, jump_m: float) -> np.ndarray:
    """For the valid returns of a scan (in order), True where a neighbouring beam's range differs by over
    ``jump_m`` or has no return."""
    r = np.asarray(ranges, dtype=np.float64)
    valid = np.isfinite(r)
    pad = np.r_[np.nan, r, np.nan]
    with np.errstate(invalid="ignore"):
        left = ~(np.abs(pad[1:-1] - pad[:-2]) <= jump_m)
        right = ~(np.abs(pad[1:-1] - pad[2:]) <= jump_m)
    return (left | right)[valid]


def _pinhole(info: CameraInfo) -> PinholeCamera:
    cam = camera_from_info(info)
    if not isinstance(cam, PinholeCamera):
        raise ValueError(f"mapper: camera {info.name!r} must be a pinhole camera (got {info.model!r})")
    return cam


class Mapper:
    def __init__(self, start_pose, laser: LaserInfo, thermal: CameraInfo | None = None, detector=None,
                 config: MapperConfig | None = None, extrinsics: CameraLaserExtrinsics | None = None,
                 radiometry: Radiometry | None = None, t0: float = 0.0, rgb: CameraInfo | None = None,
                 rgb_detector=None) -> None:
        """``thermal`` (with ``detector``, the thermal person detector) feeds the temperature layer, hot spots and
        person objects; ``rgb`` with ``rgb_detector`` adds objects of ``config.rgb_labels``. ``extrinsics`` and
        ``radiometry`` are the thermal camera's calibrations (default: from the mounts and its CameraInfo)."""
        self.config = cfg = config or MapperConfig()
        self.laser, self.thermal = laser, thermal
        self.localiser = Localiser(start_pose, cfg.localiser, t0=t0)
        self.grid = OccupancyGrid(cfg.grid)
        self.temperature = TemperatureLayer(cfg.grid)
        self.objects = ObjectsLayer()
        self.matcher = ScanMatcher(cfg.match) if cfg.scan_matching else None
        self.path: list[tuple[float, float, float, float]] = []  # (t, x, y, theta) of the poses used
        self.timings = MapperTimings()
        self.camera: PinholeCamera | None = None
        self.views: list[DetectionView] = []
        if thermal is not None:
            self.camera = _pinhole(thermal)
            self.extrinsics = extrinsics or CameraLaserExtrinsics.from_mounts(thermal, laser)
            self.radiometry = radiometry or Radiometry.from_info(thermal)
            if detector is not None:
                trained = Radiometry(*cfg.detector_range_c)
                self.views.append(DetectionView(thermal, self.camera, self.extrinsics, detector, cfg.thermal_labels,
                                                "thermal_detector", lambda img: self.radiometry.remap(img, trained),
                                                cfg.person_warm_c))
        if rgb is not None and rgb_detector is not None:
            self.views.append(DetectionView(rgb, _pinhole(rgb), CameraLaserExtrinsics.from_mounts(rgb, laser),
                                            rgb_detector, cfg.rgb_labels, "rgb_detector"))
        self.last_match: MatchResult | None = None

    # -- geometry ----------------------------------------------------------------------------------------------
    def sensor_pose(self, pose) -> tuple[float, float, float]:
        """World pose (x, y, heading) of the laser for a body pose."""
        x, y, th = (float(v) for v in pose)
        mx, my, _ = self.laser.mount_m
        c, s = math.cos(th), math.sin(th)
        return x + c * mx - s * my, y + s * mx + c * my, th + self.laser.yaw_rad

    def to_world(self, points_sensor: np.ndarray, pose) -> np.ndarray:
        sx, sy, sth = self.sensor_pose(pose)
        c, s = math.cos(sth), math.sin(sth)
        p = np.asarray(points_sensor, dtype=np.float64).reshape(-1, 2)
        return np.stack([sx + c * p[:, 0] - s * p[:, 1], sy + s * p[:, 0] + c * p[:, 1]], axis=1)

    # -- the tick ----------------------------------------------------------------------------------------------
    def update(self, bundle: FrameBundle, pose=None, cov=None) -> np.ndarray:
        """Fold one tick into the map; returns the body pose the scan was placed with.

        Without ``pose`` the mapper's own localisation filter is fed from the bundle; a caller that already
        localises (the mission's Localise behaviour) passes its pose and 3x3 covariance instead.
        """
        if pose is None:
            loc = self.localiser
            loc.predict(bundle.t, bundle.odometry, bundle.imu)
            if bundle.marker is not None:
                loc.update_marker(bundle.t, bundle.marker)
            pose, cov = loc.pose, loc.cov
        pose = np.asarray(pose, dtype=np.float64).reshape(3)
        cov = np.diag([0.05 ** 2, 0.05 ** 2, 0.02 ** 2]) if cov is None else np.asarray(cov, dtype=np.float64)
        scan = bundle.scans.get(self.laser.name)
        if scan is not None:
            if self.matcher is not None:
                t0 = time.perf_counter()
                res = self.matcher.match(self.grid, scan.points(), (*self.laser.mount_m[:2], self.laser.yaw_rad),
                                         pose, cov)
                self.timings.match_ms.append(1000.0 * (time.perf_counter() - t0))
                self.last_match = res
                pose = res.pose
            self.integrate_scan(scan, pose)
            temps = None
            image = bundle.images.get(self.thermal.name) if self.thermal is not None else None
            if image is not None:
                temps = self.integrate_thermal(image, scan, pose, bundle.t)
            for view in self.views:
                img = bundle.images.get(view.info.name)
                if img is not None:
                    self.detect(view, img, scan, pose, bundle.t, temps if view.info is self.thermal else None)
        self.path.append((float(bundle.t), float(pose[0]), float(pose[1]), float(pose[2])))
        return np.asarray(pose, dtype=float)

    def integrate_scan(self, scan: LaserScan, pose) -> None:
        t0 = time.perf_counter()
        sx, sy, sth = self.sensor_pose(pose)
        info = scan.info
        ends, hit = beam_ends((sx, sy), sth + info.angles, scan.ranges, info.range_max,
                              self.config.grid.max_free_range_m)
        self.grid.update_scan((sx, sy), ends, hit)
        self.timings.scan_ms.append(1000.0 * (time.perf_counter() - t0))

    def integrate_thermal(self, image: np.ndarray, scan: LaserScan, pose, t: float) -> np.ndarray:
        """Temperatures of the scan's valid returns (returned, NaN where unseen) into the layer, and hot spots."""
        if self.camera is None:
            raise ValueError("mapper: no thermal camera configured")
        cfg = self.config
        t0 = time.perf_counter()
        pts = scan.points()
        temps = surface_temperatures(pts, image, self.camera, self.extrinsics, self.radiometry,
                                     float(self.laser.mount_m[2]), cfg.band_m, cfg.band_samples)
        temps[edge_returns(scan.ranges, cfg.edge_jump_m)] = np.nan
        world = self.to_world(pts, pose)
        self.temperature.update(world, temps, t)
        self._hot_spots(world, temps, t)
        self.timings.thermal_ms.append(1000.0 * (time.perf_counter() - t0))
        return temps

    def _hot_spots(self, world: np.ndarray, temps: np.ndarray, t: float) -> None:
        cfg = self.config
        hot = np.flatnonzero(np.nan_to_num(temps, nan=-np.inf) >= cfg.hot_spot_c)
        if len(hot) < cfg.hot_spot_min_returns:
            return
        gaps = np.hypot(*np.diff(world[hot], axis=0).T) > cfg.hot_spot_join_m
        for group in np.split(hot, np.flatnonzero(gaps) + 1):
            if len(group) < cfg.hot_spot_min_returns:
                continue
            t_max = float(np.max(temps[group]))
            conf = float(min(1.0, 0.5 + (t_max - cfg.hot_spot_c) / 20.0))
            self.objects.observe("hot_spot", world[group].mean(axis=0), conf, t, temperature_c=t_max,
                                 source="thermal_hot_spot")

    def detect(self, view: DetectionView, image: np.ndarray, scan: LaserScan, pose, t: float,
               temps: np.ndarray | None = None) -> int:
        """Run ``view``'s detector (on every ``detect_every``-th call) and add its placed detections; returns how
        many were placed. ``temps``: the scan's return temperatures when ``view`` is the thermal camera."""
        cfg = self.config
        view.frames += 1
        if (view.frames - 1) % max(1, cfg.detect_every):
            return 0
        t0 = time.perf_counter()
        img = view.prepare(image) if view.prepare is not None else image
        dets = [d for d in view.detector.detect(img) if d.label in view.labels and d.score >= cfg.min_detection_score]
        placed = 0
        pts = scan.points()
        if dets and len(pts):
            pc = np.c_[pts, np.zeros(len(pts))] @ np.asarray(view.extrinsics.rotation).T + view.extrinsics.translation
            world = self.to_world(pts, pose)
            for d in dets:
                chosen = self.place_detection(view, d.box, pc, temps, image.shape[0])
                if chosen is None:
                    continue
                temp = None
                if temps is not None and np.isfinite(temps[chosen]).any():
                    temp = float(np.nanmax(temps[chosen]))
                self.objects.observe(d.label, world[chosen].mean(axis=0), float(d.score), t, temperature_c=temp,
                                     source=view.source)
                placed += 1
        self.timings.detect_ms.append(1000.0 * (time.perf_counter() - t0))
        return placed

    def place_detection(self, view: DetectionView, box, points_cam: np.ndarray, temps: np.ndarray | None,
                        image_height: int) -> np.ndarray | None:
        """Indices of the laser returns (``points_cam``: in ``view``'s optical frame) a detection box stands on.

        The returns projecting into the central ``box_core`` of the box's columns are split into clusters
        along the optical axis (gaps over ``cluster_m``); the nearest cluster is chosen that is warm enough
        (thermal views: median temperature at least ``view.warm_c``) and, when the box's bottom edge is inside
        the image (the feet or wheels are seen), lies where that edge meets the floor (within 25 %).
        """
        cfg, cam = self.config, view.camera
        z = points_cam[:, 2]
        front = z > 0.3
        u = np.where(front, cam.fx * points_cam[:, 0] / np.where(front, z, 1.0) + cam.cx, -1e9)
        x, y, w, h = box
        half, cx = 0.5 * w * cfg.box_core, x + 0.5 * w
        idx = np.flatnonzero(front & (u >= cx - half) & (u <= cx + half))
        if len(idx) < cfg.min_cluster_returns:
            return None
        idx = idx[np.argsort(z[idx])]
        splits = np.flatnonzero(np.diff(z[idx]) > cfg.cluster_m) + 1
        d_floor = None
        bottom = y + h
        if bottom < image_height - 3 and bottom - cam.cy > 2.0:
            d_floor = cam.fy * float(view.info.mount_m[2]) / (bottom - cam.cy)
        for group in np.split(idx, splits):
            if len(group) < cfg.min_cluster_returns:
                continue
            if temps is not None and view.warm_c is not None:
                tg = temps[group]
                if not np.isfinite(tg).any() or float(np.nanmedian(tg)) < view.warm_c:
                    continue
            if d_floor is not None and abs(float(np.median(z[group])) - d_floor) > max(0.5, 0.25 * d_floor):
                continue
            return group
        return None
