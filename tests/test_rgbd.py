"""An RGB-D camera's own depth: the ``rgbd`` depth plugin (scale, validity, registration into the colour image)
and the ``rgbd`` camera kind through a rig and `run --rig`.

The depth images are real: Middlebury's Motorcycle ground truth (scikit-image), turned into the 16-bit
millimetre PNGs a RealSense or a Kinect records. Registration is checked against an independent model of
the pair: a left pixel of disparity ``d`` is seen by the right camera at ``x - d``.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from app.cli import main
from app.rig import RigError, load_rig, rig_from_dict
from app.rig_source import RigSource
from app.sources.base import SourceError
from perception.calibration.calibration_file import CalibrationFile, CameraCalibration, write_calibration
from perception.calibration.stereo_formats import StereoCalibration
from perception.depth import DepthError, create_depth
from tests.test_stereo_depth import BASELINE_MM, CX, CY, DOFFS_PX, F_PX

skimage_data = pytest.importorskip("skimage.data")

B_M = BASELINE_MM / 1000.0
K_LEFT = np.array([[F_PX, 0.0, CX], [0.0, F_PX, CY], [0.0, 0.0, 1.0]])
K_RIGHT = K_LEFT + np.array([[0.0, 0.0, DOFFS_PX], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])

RIG = """
name = "rgbd"
rate_hz = 10
[[cameras]]
name = "rs"
kind = "rgbd"
source = ["colour", "depth"]
calibration = "colour.yaml"
[cameras.depth_options]
max_m = 10.0
[drive]
sink = "null"
max_linear_mps = 0.3
max_angular_rps = 0.8
max_accel_mps2 = 0.5
"""


@pytest.fixture(scope="module")
def scene(tmp_path_factory):
    left_rgb, right_rgb, disp = skimage_data.stereo_motorcycle()
    valid = np.isfinite(disp)
    truth_m = np.where(valid, F_PX * B_M / np.where(valid, disp + DOFFS_PX, 1.0), np.nan)
    raw_mm = np.where(valid, np.rint(np.nan_to_num(truth_m) * 1000.0), 0).astype(np.uint16)
    d = tmp_path_factory.mktemp("rgbd")
    (d / "colour").mkdir()
    (d / "depth").mkdir()
    left = np.ascontiguousarray(left_rgb[:, :, ::-1])
    for k in range(3):
        cv2.imwrite(str(d / "colour" / f"{k:03d}.png"), left)
        cv2.imwrite(str(d / "depth" / f"{k:03d}.png"), raw_mm)
    h, w = disp.shape
    write_calibration(d / "colour.yaml", CalibrationFile("intrinsics", {"rs": CameraCalibration(
        "rs", "pinhole", w, h, K_LEFT, np.zeros(4), 0.0)}))
    (d / "rig.toml").write_text(RIG)
    return d, left, right_rgb[:, :, ::-1].copy(), disp, valid, truth_m, raw_mm


def test_aligned_depth_is_the_raw_image_scaled(scene) -> None:
    _, left, _, _, valid, truth_m, raw_mm = scene
    res = create_depth("rgbd").compute(left, raw_mm)
    assert res.depth_m.dtype == np.float32 and res.depth_m.shape == raw_mm.shape
    assert np.nanmax(np.abs(res.depth_m[valid] - truth_m[valid])) <= 0.0005 + 1e-6  # millimetre rounding
    assert np.isnan(res.depth_m[~valid]).all()  # the sensor's zeros
    # TUM RGB-D's unit (1/5000 m), and the range limits
    raw_tum = np.where(valid, np.rint(np.nan_to_num(truth_m) * 5000.0), 0).astype(np.uint16)
    tum = create_depth("rgbd", depth_scale_m=0.0002).compute(left, raw_tum)
    assert np.nanmax(np.abs(tum.depth_m[valid] - truth_m[valid])) <= 0.0001 + 1e-6
    near = create_depth("rgbd", min_m=2.0, max_m=3.0).compute(left, raw_mm).depth_m
    finite = near[np.isfinite(near)]
    assert finite.size and finite.min() > 2.0 and finite.max() <= 3.0


def test_registration_into_the_colour_camera_matches_the_pairs_geometry(scene) -> None:
    """Depth seen by the left camera, registered into the right one (colour = right, depth = left here),
    against where each left pixel lands by its ground-truth disparity (nearest surface wins)."""
    _, _, right, disp, valid, truth_m, raw_mm = scene
    h, w = disp.shape
    # the file's X_right = R X_left + T, with colour as "left" and depth as "right": X_depth = X_colour + (B, 0, 0)
    reg = StereoCalibration(K_RIGHT, np.zeros(5), K_LEFT, np.zeros(5), np.eye(3), np.array([B_M, 0.0, 0.0]), w, h)
    got = create_depth("rgbd", registration=reg, dilate=False).compute(right, raw_mm).depth_m
    expected = np.full((h, w), np.inf)
    ys, xs = np.nonzero(valid)
    xr = np.rint(xs - disp[ys, xs]).astype(int)
    inside = (xr >= 0) & (xr < w)
    np.minimum.at(expected, (ys[inside], xr[inside]), truth_m[ys[inside], xs[inside]])
    both = np.isfinite(expected) & np.isfinite(got)
    assert both.sum() >= 0.95 * np.isfinite(expected).sum()  # measured 306914 of 306918
    rel = np.abs(got[both] - expected[both]) / expected[both]
    assert float(np.median(rel)) <= 0.001 and float(np.mean(rel <= 0.01)) >= 0.99  # measured 8e-5, 99.98 %


@pytest.mark.parametrize("options, message", [
    ({"depth_scale_m": 0.0}, "depth_scale_m must be > 0"),
    ({"min_m": 3.0, "max_m": 2.0}, "max_m (2.0) must be above min_m"),
    ({"max_m": float("nan")}, "max_m must be a finite number"),
])
def test_bad_options_are_refused(options, message) -> None:
    with pytest.raises(DepthError, match=message.replace("(", r"\(").replace(")", r"\)")):
        create_depth("rgbd", **options)


def test_bad_depth_images_are_named(scene) -> None:
    _, left, _, _, _, _, raw_mm = scene
    p = create_depth("rgbd")
    with pytest.raises(DepthError, match="uint16 .* or float metres, this one is uint8"):
        p.compute(left, (raw_mm // 256).astype(np.uint8))
    with pytest.raises(DepthError, match="an unaligned depth needs calibration"):
        p.compute(left, raw_mm[::2, ::2])


def test_rig_bundles_carry_the_cameras_own_depth(scene) -> None:
    d, left, _, _, valid, truth_m, _ = scene
    rig = load_rig(d / "rig.toml")
    assert rig.cameras[0].depth == "rgbd" and rig.mission.camera == "rs"
    src = RigSource(rig)
    try:
        info = src.info.robots["rgbd"].cameras
        assert set(info) == {"rs"} and info["rs"].has_depth  # the depth image is not a camera of its own
        assert (info["rs"].fx, info["rs"].cx) == (pytest.approx(F_PX), pytest.approx(CX))
        bundles = [src.read() for _ in range(3)]
        assert src.read() is None
    finally:
        src.close()
    for b in bundles:
        f = b["rgbd"]
        assert set(f.images) == {"rs"} and f.images["rs"].shape == left.shape
        assert f.depth is not None and f.depth.shape == left.shape[:2]
        assert np.nanmax(np.abs(f.depth[valid] - truth_m[valid])) <= 0.0005 + 1e-6


def test_run_rig_with_an_rgbd_camera(scene, tmp_path: Path) -> None:
    d = scene[0]
    report, trace = tmp_path / "r.json", tmp_path / "t.jsonl"
    assert main(["run", "--rig", str(d / "rig.toml"), "--dry-run", "--max-ticks", "3", "--quiet",
                 "--report", str(report), "--trace", str(trace)]) == 0
    out = json.loads(report.read_text())
    assert out["ended"] == "completed" and out["ticks"] == 3
    lines = [json.loads(x) for x in trace.read_text().splitlines() if x.strip()]
    assert all(np.all(np.isfinite(x["cmd"])) for x in lines if "cmd" in x)


def _problems(scene, **change) -> list[str]:
    d = scene[0]
    cam = {"name": "rs", "kind": "rgbd", "source": [str(d / "colour"), str(d / "depth")], "hfov_deg": 60.0}
    cam.update(change)
    cam = {k: v for k, v in cam.items() if v is not None}
    raw = {"name": "r", "rate_hz": 10, "cameras": [cam],
           "drive": {"sink": "null", "max_linear_mps": 0.3, "max_angular_rps": 0.8, "max_accel_mps2": 0.5}}
    with pytest.raises(RigError) as exc:
        rig_from_dict(raw, "t.toml")
    return exc.value.problems


@pytest.mark.parametrize("change, expected", [
    ({"source": "colour"}, "cameras.rs.source: a rgbd camera takes two sources, [colour, depth]"),
    ({"depth": "stereo_sgbm"}, "cameras.rs.depth: 'stereo_sgbm' takes a stereo pair and kind = 'rgbd' is not one"),
    ({"depth_options": {"depth_scale_m": 0.0}}, "cameras.rs.depth_options: rgbd: depth_scale_m must be > 0"),
    ({"depth_options": {"scale": 0.001}}, "cameras.rs.depth_options.scale: unknown key"),
    ({"hfov_deg": None}, "cameras.rs.hfov_deg: missing"),
])
def test_each_rgbd_rig_problem_is_named(scene, change, expected) -> None:
    got = _problems(scene, **change)
    assert any(p.startswith(expected) for p in got), got


def test_rgbd_depth_plugin_on_a_stereo_camera_is_refused(scene) -> None:
    d = scene[0]
    raw = {"name": "r", "rate_hz": 10, "cameras": [{"name": "zed", "kind": "stereo_sbs", "source": str(d / "colour"),
                                                    "hfov_deg": 60.0, "depth": "rgbd"}],
           "drive": {"sink": "null", "max_linear_mps": 0.3, "max_angular_rps": 0.8, "max_accel_mps2": 0.5}}
    with pytest.raises(RigError) as exc:
        rig_from_dict(raw, "t.toml")
    assert any("'rgbd' takes an RGB-D camera and kind = 'stereo_sbs' is not one" in p for p in exc.value.problems)


def test_an_8_bit_depth_folder_is_refused_when_the_camera_opens(scene, tmp_path: Path) -> None:
    d = scene[0]
    (tmp_path / "depth8").mkdir()
    cv2.imwrite(str(tmp_path / "depth8" / "000.png"), np.full((8, 8), 100, np.uint8))
    rig = rig_from_dict({"name": "r", "rate_hz": 10, "cameras": [
        {"name": "rs", "kind": "rgbd", "source": [str(d / "colour"), str(tmp_path / "depth8")], "hfov_deg": 60.0}],
        "drive": {"sink": "null", "max_linear_mps": 0.3, "max_angular_rps": 0.8, "max_accel_mps2": 0.5}}, "t.toml")
    with pytest.raises(SourceError, match="is not a depth image"):
        RigSource(rig)


def test_rig_registers_unaligned_depth_with_a_stereo_calibration(scene, tmp_path: Path) -> None:
    """Colour from the right camera, depth from the left one, the pair's calibration in the project's stereo
    format (colour as left, depth as right): the bundle's depth is the right camera's view of the truth."""
    from perception.calibration.calibration_file import StereoExtrinsics

    d, _, right, disp, valid, truth_m, raw_mm = scene
    h, w = disp.shape
    (tmp_path / "colour").mkdir()
    cv2.imwrite(str(tmp_path / "colour" / "000.png"), right)
    cams = {"left": CameraCalibration("left", "pinhole", w, h, K_RIGHT, np.zeros(4)),
            "right": CameraCalibration("right", "pinhole", w, h, K_LEFT, np.zeros(4))}
    write_calibration(tmp_path / "pair.yaml", CalibrationFile("stereo", cams, stereo=StereoExtrinsics(
        np.eye(3), np.array([B_M, 0.0, 0.0]), np.eye(3), np.eye(3))))
    rig = rig_from_dict({"name": "r", "rate_hz": 10, "cameras": [
        {"name": "rs", "kind": "rgbd", "source": [str(tmp_path / "colour"), str(d / "depth")],
         "calibration": str(tmp_path / "pair.yaml")}],
        "drive": {"sink": "null", "max_linear_mps": 0.3, "max_angular_rps": 0.8, "max_accel_mps2": 0.5}}, "t.toml")
    src = RigSource(rig)
    try:
        assert src.info.robots["r"].cameras["rs"].cx == pytest.approx(CX + DOFFS_PX)  # the colour camera's
        depth = src.read()["r"].depth
    finally:
        src.close()
    ys, xs = np.nonzero(valid)
    xr = np.rint(xs - disp[ys, xs]).astype(int)
    inside = (xr >= 0) & (xr < w)
    expected = np.full((h, w), np.inf)
    np.minimum.at(expected, (ys[inside], xr[inside]), truth_m[ys[inside], xs[inside]])
    both = np.isfinite(expected) & np.isfinite(depth)
    assert both.sum() >= 0.95 * np.isfinite(expected).sum()
    assert float(np.median(np.abs(depth[both] - expected[both]) / expected[both])) <= 0.002


def test_rgbd_source_keeps_16_bits_and_ends_with_either_side(scene, tmp_path: Path) -> None:
    from app.sources.registry import create_source

    d = scene[0]
    (tmp_path / "depth").mkdir()
    for k in range(2):  # one frame fewer than the colour side
        cv2.imwrite(str(tmp_path / "depth" / f"{k:03d}.png"), np.full((4, 5), 40000 + k, np.uint16))
    src = create_source("rgbd", camera="rs", source=[str(d / "colour"), str(tmp_path / "depth")], rate_hz=5.0)
    try:
        assert src.names == ("rs", "rs_depth")
        t, images = src.read()
        assert t == 0.0 and images["rs_depth"].dtype == np.uint16 and int(images["rs_depth"][0, 0]) == 40000
        assert images["rs"].ndim == 3
        assert src.read() is not None and src.read() is None
    finally:
        src.close()
    with pytest.raises(SourceError, match=r"source must be two, \[colour, depth\]"):
        create_source("rgbd", camera="rs", source=str(d / "colour"), rate_hz=5.0)
