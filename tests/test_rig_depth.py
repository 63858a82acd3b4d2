"""A stereo_sbs rig camera with ``depth = "stereo_sgbm"``: dense depth of the rectified left image in every
FrameBundle, the tracking camera's CameraInfo saying so, and `run --rig` through the mission; on Middlebury's
Motorcycle pair as scikit-image ships it (side by side), against its ground truth. And each new rig problem
named by its key."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from app.cli import main
from app.rig import RigError, load_rig, rig_from_dict
from app.rig_source import RigSource
from perception.obstacles import free_space_from_depth
from perception.projection import box_depth
from perception.ranging.depth_image import DepthImageRanging
from tests.test_stereo_depth import BASELINE_MM, CX, CY, DOFFS_PX, F_PX, _calib_txt

skimage_data = pytest.importorskip("skimage.data")

RIG = """
name = "motorcycle"
rate_hz = 10
[[cameras]]
name = "zed"
kind = "stereo_sbs"
source = "frames"
calibration = "calib.txt"
depth = "stereo_sgbm"
[cameras.depth_options]
num_disparities = 64
block_size = 5
[drive]
sink = "null"
max_linear_mps = 0.3
max_angular_rps = 0.8
max_accel_mps2 = 0.5
"""


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    left_rgb, right_rgb, disp = skimage_data.stereo_motorcycle()
    d = tmp_path_factory.mktemp("sbs")
    (d / "frames").mkdir()
    sbs = np.ascontiguousarray(np.hstack([left_rgb, right_rgb])[:, :, ::-1])
    for k in range(3):
        cv2.imwrite(str(d / "frames" / f"{k:03d}.png"), sbs)
    h, w = left_rgb.shape[:2]
    (d / "calib.txt").write_text(_calib_txt(w, h))
    (d / "rig.toml").write_text(RIG)
    valid = np.isfinite(disp)
    truth_m = np.where(valid, F_PX * BASELINE_MM / 1000.0 / np.where(valid, disp + DOFFS_PX, 1.0), np.nan)
    return d, left_rgb, valid, truth_m


def assert_depth_matches_truth(depth, shape, valid, truth_m) -> None:
    """A rig's depth map of the Motorcycle pair against its ground truth (shared with tests/test_stereo_pair.py)."""
    assert depth is not None and depth.dtype == np.float32 and depth.shape == shape
    # over the pixels with a ground truth and a depth (87 % of the former; the rest, the left band no
    # right pixel sees and textureless far background, are NaN): measured 2.592 m against 2.625 m, 1.3 %
    both = valid & np.isfinite(depth)
    assert both.sum() >= 0.8 * valid.sum()
    got, truth = float(np.median(depth[both])), float(np.median(truth_m[both]))
    assert abs(got - truth) / truth <= 0.02, (got, truth)
    # per pixel, a pixel without a depth counting as a miss (tests/test_stereo_depth.py's bar): 0.32 %
    rel = np.abs(depth[valid] - truth_m[valid]) / truth_m[valid]
    assert float(np.median(np.where(np.isfinite(rel), rel, np.inf))) <= 0.02
    assert np.all(depth[np.isfinite(depth)] > 0)


def test_bundles_carry_the_left_images_depth(scene) -> None:
    d, left_rgb, valid, truth_m = scene
    rig = load_rig(d / "rig.toml")
    assert rig.cameras[0].depth == "stereo_sgbm" and rig.mission.camera == "zed_left"
    src = RigSource(rig)
    try:
        info = src.info.robots["motorcycle"].cameras
        left = info["zed_left"]
        assert left.has_depth and not info["zed_right"].has_depth
        # Middlebury's pair comes rectified: the rectified left camera is cam0
        assert (left.width, left.height) == (741, 500)
        assert (left.fx, left.cx, left.cy) == (pytest.approx(F_PX), pytest.approx(CX), pytest.approx(CY))
        assert info["zed_right"].mount_m[1] == pytest.approx(-BASELINE_MM / 1000.0)  # a baseline to its right
        bundles = [src.read() for _ in range(3)]
        assert src.read() is None
    finally:
        src.close()
    for b in bundles:
        f = b["motorcycle"]
        assert_depth_matches_truth(f.depth, left_rgb.shape[:2], valid, truth_m)
        assert f.images["zed_left"].shape == left_rgb.shape
    # what the mission does with it: the depth_image ranging gets a range off a box, MapObstacles free space
    f = bundles[0]["motorcycle"]
    box = (300.0, 200.0, 100.0, 100.0)
    m = DepthImageRanging().measure(f, box, left, np.zeros(3), None, 0.0)
    truth = box_depth(truth_m.astype(np.float32), box)
    assert m.world is not None and m.depth is not None and truth is not None
    assert m.depth.depth_m == pytest.approx(truth.depth_m, rel=0.02)
    free = free_space_from_depth(f.depth, left)
    assert free.unknown is None or not free.unknown.all()


def test_run_rig_with_depth(scene, tmp_path: Path) -> None:
    d = scene[0]
    report = tmp_path / "r.json"
    assert main(["run", "--rig", str(d / "rig.toml"), "--dry-run", "--max-ticks", "3", "--quiet",
                 "--report", str(report)]) == 0
    out = json.loads(report.read_text())
    assert out["ended"] == "completed" and out["ticks"] == 3


def _problems(raw: dict) -> list[str]:
    with pytest.raises(RigError) as exc:
        rig_from_dict(raw, "t.toml")
    return exc.value.problems


@pytest.mark.parametrize("change, expected", [
    ({"depth": "stereo_bm"}, "cameras.zed.depth: unknown depth plugin 'stereo_bm' (did you mean 'stereo_sgbm'?)"),
    ({"kind": "images"}, "cameras.zed.depth: 'stereo_sgbm' takes a stereo pair and kind = 'images' is not one"),
    ({"calibration": "mono.txt"}, "cameras.zed.calibration: not a stereo calibration"),
    ({"calibration": None}, "cameras.zed.calibration: missing (depth = 'stereo_sgbm' needs a stereo calibration"),
    ({"depth_options": {"num_disparity": 64}}, "cameras.zed.depth_options.num_disparity: unknown key"),
    ({"depth_options": {"num_disparities": 60}}, "cameras.zed.depth_options: stereo_sgbm: num_disparities must be"),
    ({"depth_options": {"wls": 1}}, "cameras.zed.depth_options.wls: expected bool"),
])
def test_each_depth_problem_is_named(scene, change, expected) -> None:
    d = scene[0]
    (d / "mono.txt").write_text("not a calibration\n")
    cam = {"name": "zed", "kind": "stereo_sbs", "source": str(d / "frames"), "calibration": str(d / "calib.txt"),
           "depth": "stereo_sgbm"}
    cam.update({k: str(d / v) if k == "calibration" and v else v for k, v in change.items()})
    cam = {k: v for k, v in cam.items() if v is not None}
    raw = {"name": "r", "rate_hz": 10, "cameras": [cam],
           "drive": {"sink": "null", "max_linear_mps": 0.3, "max_angular_rps": 0.8, "max_accel_mps2": 0.5}}
    got = _problems(raw)
    assert any(p.startswith(expected) for p in got), got
    assert len([p for p in got if "depth" in p or "calibration" in p]) == 1, got
