"""Folders of calibration views: a user's own images (``calibrate --images DIR``), the simulator's (``--save-views``).

Layout, by calibration kind (images are PNG or JPG; grey, colour or 16-bit, see :func:`read_grey`):

- ``intrinsics``, ``omni``: every image in the folder, in name order.
- ``stereo``: pairs named ``left_<id>.<ext>`` and ``right_<id>.<ext>`` (for example ``left_007.png`` and
  ``right_007.png``); an id with only one side is refused.
- ``camera-laser``: the images and ``scans.json``, one laser scan per image::

      {"format": "target-tracker-laser-scans", "version": 1,
       "angle_min_rad": -2.35619, "angle_increment_rad": 0.0043633, "range_min_m": 0.1, "range_max_m": 30.0,
       "range_noise_m": 0.01,
       "views": [{"image": "view_000.png", "ranges": [4.21, 4.20, ...]}, ...]}

  The fields are those of a ROS ``sensor_msgs/LaserScan``; the laser frame is x forward, y left, z up,
  the scan in its z = 0 plane. ``ranges`` holds one range per beam (``null``, 0 or out-of-limits
  values are no return). A view may add ``"board_window_rad": [a0, a1]`` to say between which beam
  angles the board lies; otherwise the board's run of beams is found in the scan (see
  :func:`perception.calibration.camera_laser.find_board_segment`).
- Optional ``truth.json`` (the simulator writes it): the true models, so errors can be reported.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from perception.calibration import CalibrationError
from perception.calibration.camera_laser import ScanGeometry

IMAGE_EXTS = (".png", ".jpg", ".jpeg")
SCANS_FILE = "scans.json"
TRUTH_FILE = "truth.json"
SCANS_FORMAT = "target-tracker-laser-scans"
_STEREO_NAME = re.compile(r"^(left|right)_(.+)$")


@dataclass
class ViewInput:
    """Calibration views, wherever they came from; names label them in messages and reports."""

    kind: str
    names: list[str]
    images: list[np.ndarray]  # grey uint8, the (left) camera
    right_images: list[np.ndarray] | None = None
    scans: list[np.ndarray] | None = None
    scan_geometry: ScanGeometry | None = None
    windows: list[tuple[float, float] | None] | None = None
    truth: dict[str, Any] | None = None
    source: str = ""

    @property
    def image_size(self) -> tuple[int, int]:
        h, w = self.images[0].shape[:2]
        return int(w), int(h)


def read_grey(path: Path) -> np.ndarray:
    """An image as grey uint8: colour is converted, 16-bit (radiometric) images are stretched to their
    0.5-99.5th percentiles."""
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise CalibrationError(f"{path}: not a readable image")
    if img.ndim == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2GRAY if img.shape[2] == 4 else cv2.COLOR_BGR2GRAY)
    if img.dtype != np.uint8:
        f = img.astype(np.float64)
        lo, hi = np.percentile(f, [0.5, 99.5])
        img = np.clip((f - lo) * 255.0 / max(hi - lo, 1e-9), 0, 255).astype(np.uint8)
    return img


def _images_in(directory: Path) -> list[Path]:
    return sorted(p for p in directory.iterdir() if p.is_file() and p.suffix.lower() in IMAGE_EXTS)


def _same_size(paths: list[Path], images: list[np.ndarray]) -> None:
    h, w = images[0].shape[:2]
    for p, im in zip(paths, images, strict=True):
        if im.shape[:2] != (h, w):
            raise CalibrationError(f"{p}: {im.shape[1]}x{im.shape[0]} pixels, but {paths[0].name} is {w}x{h}; "
                                   f"all views must come from one camera at one resolution")


def _read_scans(directory: Path) -> tuple[ScanGeometry, list[dict[str, Any]]]:
    path = directory / SCANS_FILE
    if not path.is_file():
        raise CalibrationError(f"{directory}: camera-laser views need {SCANS_FILE} (one laser scan per image)")
    try:
        doc = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise CalibrationError(f"{path}: not JSON ({exc})") from exc
    if not isinstance(doc, dict) or doc.get("format") != SCANS_FORMAT:
        raise CalibrationError(f"{path}: format must be {SCANS_FORMAT!r}")
    for key in ("angle_min_rad", "angle_increment_rad", "views"):
        if key not in doc:
            raise CalibrationError(f"{path}: missing key {key!r}")
    views = doc["views"]
    if not isinstance(views, list) or not views:
        raise CalibrationError(f"{path}: views must be a non-empty list")
    n = None
    for k, v in enumerate(views):
        if not isinstance(v, dict) or "image" not in v or "ranges" not in v:
            raise CalibrationError(f"{path}: views[{k}] needs 'image' and 'ranges'")
        if n is None:
            n = len(v["ranges"])
        elif len(v["ranges"]) != n:
            raise CalibrationError(f"{path}: views[{k}].ranges has {len(v['ranges'])} beams, views[0] has {n}")
    geom = ScanGeometry(float(doc["angle_min_rad"]), float(doc["angle_increment_rad"]), int(n or 0),
                        float(doc.get("range_min_m", 0.1)), float(doc.get("range_max_m", 30.0)),
                        float(doc.get("range_noise_m", 0.01)))
    if geom.angle_increment_rad <= 0 or geom.n_beams < 3:
        raise CalibrationError(f"{path}: angle_increment_rad must be > 0 and scans need at least 3 beams")
    return geom, views


def read_views(directory: str | Path, kind: str) -> ViewInput:
    d = Path(directory)
    if not d.is_dir():
        raise CalibrationError(f"{d}: no such folder of calibration images")
    truth = None
    if (d / TRUTH_FILE).is_file():
        try:
            truth = json.loads((d / TRUTH_FILE).read_text())
        except json.JSONDecodeError as exc:
            raise CalibrationError(f"{d / TRUTH_FILE}: not JSON ({exc})") from exc
    if kind == "stereo":
        sides: dict[str, dict[str, Path]] = {"left": {}, "right": {}}
        for p in _images_in(d):
            m = _STEREO_NAME.match(p.stem)
            if m:
                sides[m.group(1)][m.group(2)] = p
        ids = sorted(set(sides["left"]) | set(sides["right"]))
        if not ids:
            raise CalibrationError(f"{d}: no stereo images (expected left_<id>.png and right_<id>.png pairs)")
        lonely = [f"{s}_{i}" for i in ids for s in ("left", "right") if i not in sides[s]]
        if lonely:
            raise CalibrationError(f"{d}: images without their other half: {', '.join(lonely)}")
        lp, rp = [sides["left"][i] for i in ids], [sides["right"][i] for i in ids]
        left, right = [read_grey(p) for p in lp], [read_grey(p) for p in rp]
        _same_size(lp + rp, left + right)
        return ViewInput(kind, ids, left, right_images=right, truth=truth, source=str(d))
    if kind == "camera-laser":
        geom, views = _read_scans(d)
        paths = []
        for k, v in enumerate(views):
            p = d / str(v["image"])
            if not p.is_file():
                raise CalibrationError(f"{d / SCANS_FILE}: views[{k}].image {v['image']!r} is not in {d}")
            paths.append(p)
        images = [read_grey(p) for p in paths]
        _same_size(paths, images)
        scans = [np.array([np.nan if r is None else float(r) for r in v["ranges"]]) for v in views]
        windows = [tuple(v["board_window_rad"]) if v.get("board_window_rad") else None for v in views]
        return ViewInput(kind, [p.name for p in paths], images, scans=scans, scan_geometry=geom,
                         windows=windows, truth=truth, source=str(d))  # type: ignore[arg-type]
    paths = _images_in(d)
    if not paths:
        raise CalibrationError(f"{d}: no PNG or JPG images")
    images = [read_grey(p) for p in paths]
    _same_size(paths, images)
    return ViewInput(kind, [p.name for p in paths], images, truth=truth, source=str(d))


def write_views(directory: str | Path, views: ViewInput) -> Path:
    """Write views in the layout :func:`read_views` reads (PNG, lossless)."""
    d = Path(directory)
    try:
        d.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise CalibrationError(f"{d}: cannot write views ({exc.strerror})") from exc

    def put(fname: str, img: np.ndarray) -> None:
        if not cv2.imwrite(str(d / fname), img):
            raise CalibrationError(f"{d / fname}: cannot write")

    names = []
    for k, name in enumerate(views.names):
        if views.kind == "stereo":
            put(f"left_{name}.png", views.images[k])
            put(f"right_{name}.png", views.right_images[k])  # type: ignore[index]
        else:
            fname = name if name.lower().endswith(IMAGE_EXTS) else f"{name}.png"
            put(fname, views.images[k])
            names.append(fname)
    if views.kind == "camera-laser":
        g = views.scan_geometry
        assert g is not None and views.scans is not None
        doc = {"format": SCANS_FORMAT, "version": 1, "angle_min_rad": g.angle_min_rad,
               "angle_increment_rad": g.angle_increment_rad, "range_min_m": g.range_min_m,
               "range_max_m": g.range_max_m, "range_noise_m": g.range_noise_m,
               "views": [{"image": n, "ranges": [None if not np.isfinite(r) else round(float(r), 6) for r in s]}
                         for n, s in zip(names, views.scans, strict=True)]}
        (d / SCANS_FILE).write_text(json.dumps(doc))
    if views.truth is not None:
        (d / TRUTH_FILE).write_text(json.dumps(views.truth, indent=1))
    return d
