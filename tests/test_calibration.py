"""Calibration (perception.calibration, sim_fixtures.calibration_views, app.calibrate_command).

Each calibration recovers the simulator's truth on a few seeded views; the rendering is checked
against OpenCV's own projection; the calibration file round-trips and loads into the project's
camera types; bad input is refused with a message naming the problem.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from app.calibrate_command import calibrate
from app.cli import main
from perception.calibration import CalibrationError
from perception.calibration.board import THESIS_BOARD, Board
from perception.calibration.calibration_file import (
    CalibrationFile,
    CameraCalibration,
    load_calibration,
    write_calibration,
)
from perception.calibration.camera_laser import (
    board_plane,
    check_planes,
    find_board_segment,
    linear_solution,
    nearest_rotation,
    point_plane_distances,
    refine_point_plane,
    rotation_angle_deg,
)
from perception.calibration.corners import detect_corners
from perception.calibration.intrinsics import calibrate_intrinsics
from perception.calibration.view_files import read_views, write_views
from perception.cameras import OmniCamera, PinholeCamera
from perception.frames import CameraInfo
from sim_fixtures.calibration_views import (
    LaserSpec,
    PoseRange,
    camera_laser_views,
    flir_a325,
    intrinsic_views,
    omni_ir,
    omni_views,
    simulate_scan,
    stereo_views,
    thermal_stereo_pair,
)

PROPS = settings(max_examples=150, deadline=None)
rotations = st.tuples(st.floats(-np.pi, np.pi), st.floats(-1.5, 1.5), st.floats(-np.pi, np.pi)).map(
    lambda a: Rotation.from_euler("zyx", a).as_matrix())


# ------------------------------------------------------------------------------------------------ the board
def test_thesis_board_is_nine_by_seven_squares_of_50_mm() -> None:
    b = THESIS_BOARD
    assert (b.squares_x, b.squares_y, b.square_m) == (9, 7, 0.05)
    assert b.pattern_size == (8, 6) and b.n_corners == 48
    obj = b.object_points()
    assert obj.shape == (48, 3) and np.all(obj[:, 2] == 0)
    assert np.allclose(np.diff(obj[:8, 0]), 0.05) and np.allclose(obj[8] - obj[0], [0.0, 0.05, 0.0])
    x0, y0, x1, y1 = b.squares_extent()
    assert (x1 - x0, y1 - y0) == pytest.approx((0.45, 0.35))


# ------------------------------------------------------------------------------------------------ rendering
@pytest.mark.parametrize("cam", [flir_a325(), thermal_stereo_pair().right, omni_ir()], ids=lambda c: c.name)
def test_pixel_lift_inverts_opencv_projection(cam) -> None:
    """The renderer's per-pixel rays, projected by cv2.projectPoints / cv2.omnidir.projectPoints, land back on
    their pixels: the rendering and the calibration use exactly one lens model."""
    rng = np.random.default_rng(1)
    uv = np.stack([rng.uniform(0, cam.width - 1, 400), rng.uniform(0, cam.height - 1, 400)], axis=1)
    if cam.ring_px is not None:
        r = np.hypot(uv[:, 0] - cam.K[0, 2], uv[:, 1] - cam.K[1, 2])
        uv = uv[(r > cam.ring_px[0]) & (r < cam.ring_px[1])]
    back = cam.project(cam.lift(uv))
    assert np.abs(back - uv).max() < 1e-6


def test_rendered_corners_are_where_opencv_projects_them() -> None:
    vs = intrinsic_views(4, seed=5)
    cam, board = vs.cameras["thermal"], vs.board
    for img, (R, t) in zip(vs.images, vs.poses, strict=True):
        assert img.shape == (240, 320) and img.dtype == np.uint8
        truth = cam.project(board.object_points() @ R.T + t)
        found, _ = detect_corners(img, board)
        assert found is not None
        err = min(np.linalg.norm(found - truth, axis=1).mean(), np.linalg.norm(found[::-1] - truth, axis=1).mean())
        assert err < 0.25


def test_views_are_deterministic_for_a_seed() -> None:
    a, b, c = intrinsic_views(2, seed=3), intrinsic_views(2, seed=3), intrinsic_views(2, seed=4)
    assert all(np.array_equal(x, y) for x, y in zip(a.images, b.images, strict=True))
    assert not np.array_equal(a.images[0], c.images[0])


def test_heated_board_is_low_contrast_and_noisy() -> None:
    vs = intrinsic_views(1, seed=2)
    img, cam, (R, t), b = vs.images[0].astype(float), vs.cameras["thermal"], vs.poses[0], vs.board
    s = b.square_m
    i, j = np.meshgrid(np.arange(b.squares_x), np.arange(b.squares_y))
    centres = np.stack([(i.ravel() - 0.5) * s, (j.ravel() - 0.5) * s, np.zeros(i.size)], axis=1)
    uv = np.rint(cam.project(centres @ R.T + t)).astype(int)
    grey = img[uv[:, 1], uv[:, 0]]
    dark = b.is_dark_square(i.ravel(), j.ravel())
    contrast = np.median(grey[dark]) - np.median(grey[~dark])
    assert 15 < contrast < 60  # warm squares a few degrees above the cool ones at 8.5 grey levels per degree
    flat = img[:20, :20] - cv2.GaussianBlur(img[:20, :20], (0, 0), 3)
    assert flat.std() > 0.8  # thermal noise


# ------------------------------------------------------------------------------------------------ calibrations
def _detect(images, names, board=THESIS_BOARD):
    pts = [(n, detect_corners(im, board)[0]) for n, im in zip(names, images, strict=True)]
    return [n for n, c in pts if c is not None], [c for _, c in pts if c is not None]


def test_intrinsics_recover_the_simulated_camera() -> None:
    vs = intrinsic_views(10, seed=1)
    out, cal = calibrate("intrinsics", vs.as_input())
    t = out["truth"]
    e = out["estimate"]
    assert out["views_used"] >= 9
    assert out["reprojection_px"] < 0.2 and out["rms_px"] < 0.25
    assert abs(e["fx"] / t["fx"] - 1) < 0.03 and abs(e["fy"] / t["fy"] - 1) < 0.03
    assert abs(e["cx"] - t["cx"]) < 10 and abs(e["cy"] - t["cy"]) < 10
    assert abs(e["k1"] - t["k1"]) < 0.05
    assert out["field_error_px"]["mean"] < 12.0  # a principal point a few px off moves every ray alike
    assert set(out["std_leave_two_out"]) == {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"}
    assert all(v > 0 for v in out["std_leave_two_out"].values())
    assert out["stderr_jackknife"]["fx"] > out["std_leave_two_out"]["fx"]
    assert cal.camera().camera().fx == pytest.approx(e["fx"])


@pytest.mark.slow
def test_stereo_recovers_the_thermal_pair() -> None:
    vs = stereo_views(6, seed=2)
    out, cal = calibrate("stereo", vs.as_input())
    assert out["views_used"] == 6
    assert abs(out["baseline_err_mm"]) < 2.0 and out["T_err_mm"] < 5.0
    assert out["rotation_err_deg"] < 0.3
    assert out["reprojection_px"] < 0.2
    for side in ("left", "right"):
        assert abs(out[side]["error"]["fx"]) < 10 and abs(out[side]["error"]["cx"]) < 8
    assert cal.stereo is not None and cal.stereo.baseline_m == pytest.approx(0.2, abs=0.002)


def test_omni_recovers_xi_and_the_focal_length() -> None:
    vs = omni_views(8, seed=1)
    out, cal = calibrate("omni", vs.as_input())
    t, e = out["truth"], out["estimate"]
    assert out["views_used"] >= 7
    assert abs(e["xi"] - t["xi"]) < 0.02
    assert abs(e["fx"] - t["fx"]) < 2.0 and abs(e["cx"] - t["cx"]) < 2.0
    assert out["reprojection_px"] < 0.25 and out["field_error_px"]["max"] < 2.0
    cam = cal.camera().camera()
    assert isinstance(cam, OmniCamera) and cam.xi == pytest.approx(e["xi"])


def test_camera_laser_recovers_the_extrinsics() -> None:
    vs = camera_laser_views(12, seed=4)
    out, cal = calibrate("camera-laser", vs.as_input())
    assert out["views_used"] >= 10 and out["laser_points"] > 300
    assert out["rotation_err_deg"] < 1.5 and out["translation_err_mm"] < 40.0
    assert 4.0 < out["point_plane_mm"] < 12.0  # 1 cm range noise, seen along the board normals
    stages = out["stages"]
    assert [s["stage"].split()[0] for s in stages] == ["linear", "point-to-plane", "joint"]
    assert stages[1]["point_plane_mm"] <= stages[0]["point_plane_mm"] + 1e-6  # LM minimises exactly this
    e = cal.camera_to_laser
    assert e is not None and np.allclose(e.phi @ e.phi.T, np.eye(3), atol=1e-9)


def test_zhang_pless_linear_solution_is_exact_on_noise_free_data() -> None:
    vs = camera_laser_views(6, seed=8)
    rig, laser = vs.laser_truth, LaserSpec(range_noise_m=0.0)
    geom = laser.geometry()
    planes, pts = [], []
    rng = np.random.default_rng(0)
    for R, t in vs.poses:
        r, hit = simulate_scan(laser, vs.board, rig.phi @ R, rig.phi @ t + rig.delta, rng)
        planes.append(board_plane(R, t))
        pts.append(geom.points(r, np.flatnonzero(hit)))
    assert np.abs(point_plane_distances(rig.phi, rig.delta, planes, pts)).max() < 1e-12
    phi, delta, _ = linear_solution(planes, pts)
    assert rotation_angle_deg(phi, rig.phi) < 1e-8 and np.linalg.norm(delta - rig.delta) < 1e-10
    phi2, delta2 = refine_point_plane(Rotation.from_rotvec([0.05, -0.03, 0.02]).as_matrix() @ phi, delta + 0.03,
                                      planes, pts)
    assert rotation_angle_deg(phi2, rig.phi) < 1e-6 and np.linalg.norm(delta2 - rig.delta) < 1e-8


def test_board_segment_matches_the_beams_that_hit_the_board() -> None:
    vs = camera_laser_views(8, seed=6)
    geom = vs.laser.geometry()
    for r, hit in zip(vs.scans, vs.board_hits, strict=True):
        idx = find_board_segment(r, geom, vs.board)
        true = set(np.flatnonzero(hit))
        assert idx is not None and set(idx) <= true and len(idx) >= len(true) - 2


# ------------------------------------------------------------------------------------------------ properties
@PROPS
@given(R=rotations)
def test_nearest_rotation_is_the_identity_on_rotations(R) -> None:
    assert np.allclose(nearest_rotation(R), R, atol=1e-10)


@PROPS
@given(M=st.lists(st.floats(-2, 2), min_size=9, max_size=9).map(lambda v: np.reshape(v, (3, 3))))
def test_nearest_rotation_is_orthonormal_with_det_one(M) -> None:
    Q = nearest_rotation(M)
    assert np.allclose(Q @ Q.T, np.eye(3), atol=1e-9) and np.linalg.det(Q) == pytest.approx(1.0, abs=1e-9)


@PROPS
@given(R=rotations, noise=st.lists(st.floats(-0.1, 0.1), min_size=9, max_size=9))
def test_nearest_rotation_agrees_with_scipy(R, noise) -> None:
    """scipy's Rotation.from_matrix projects a near-rotation to the nearest rotation (Markley's method)."""
    M = R + np.reshape(noise, (3, 3))
    assert np.allclose(nearest_rotation(M), Rotation.from_matrix(M).as_matrix(), atol=1e-8)


@PROPS
@given(R=rotations, t=st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(0.5, 3)),
       xy=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5)))
def test_board_plane_holds_every_board_point(R, t, xy) -> None:
    N = board_plane(R, np.array(t))
    P = R @ np.array([xy[0], xy[1], 0.0]) + np.array(t)
    assert abs(N @ P - N @ N) < 1e-9


# ------------------------------------------------------------------------------------------------ files
def test_calibration_file_round_trips_and_loads_into_camera_types(tmp_path: Path) -> None:
    K = np.array([[721.5, 0, 162.25], [0, 720.75, 117.125], [0, 0, 1.0]])
    d = np.array([-0.16, 0.12, 0.0012, -0.0009])
    cal = CalibrationFile("intrinsics", {"thermal": CameraCalibration("thermal", "pinhole", 320, 240, K, d, 0.0,
                                                                      0.0625, 0.075, 25)},
                          metrics={"reprojection_px": 0.0625}, source="test")
    for name in ("c.yaml", "c.json"):
        back = load_calibration(write_calibration(tmp_path / name, cal))
        c = back.camera("thermal")
        assert np.array_equal(c.K, K) and np.array_equal(c.dist, d)
        assert (c.width, c.height, c.reprojection_px, c.views) == (320, 240, 0.0625, 25)
        assert back.metrics == {"reprojection_px": 0.0625} and back.source == "test"
    cam = back.camera().camera()
    assert isinstance(cam, PinholeCamera) and (cam.fx, cam.fy, cam.cx, cam.cy) == (721.5, 720.75, 162.25, 117.125)
    info = back.camera().camera_info((0.1, 0.0, 0.5), 0.2, "thermal", name="ir")
    assert isinstance(info, CameraInfo) and info.model == "pinhole" and info.mount_m == (0.1, 0.0, 0.5)
    assert info.fx == 721.5 and info.name == "ir"
    # the undistorted image the PinholeCamera describes: its pixel of a point maps back to the raw pixel
    mx, my = back.camera().undistort_maps()
    p = np.array([[0.1, -0.05, 1.0]])
    raw = cv2.projectPoints(p, np.zeros(3), np.zeros(3), K, d)[0].reshape(2)
    u, v = cam.project(p)[0][0]
    assert np.hypot(mx[round(v), round(u)] - raw[0] - (round(u) - u), my[round(v), round(u)] - raw[1]
                    - (round(v) - v)) < 0.05


def test_stereo_and_omni_files_load(tmp_path: Path) -> None:
    out, cal = calibrate("omni", omni_views(7, seed=3).as_input())
    back = load_calibration(write_calibration(tmp_path / "omni.yaml", cal))
    assert back.kind == "omni" and isinstance(back.camera().camera(), OmniCamera)
    assert back.camera().camera_info().model == "omni" and back.camera().camera_info().xi == pytest.approx(
        out["estimate"]["xi"])
    # an omni calibration with distortion cannot be dropped into OmniCamera silently
    c = back.camera()
    c.dist = np.array([0.05, 0.0, 0.0, 0.0])
    with pytest.raises(CalibrationError, match="OmniCamera has no distortion"):
        c.camera()
    assert isinstance(c.camera(ignore_distortion=True), OmniCamera)

    rig = thermal_stereo_pair()
    from perception.calibration.calibration_file import StereoExtrinsics

    cams = {s: CameraCalibration(s, "pinhole", 640, 480, c.K, c.dist) for s, c in (("left", rig.left),
                                                                                   ("right", rig.right))}
    st_cal = CalibrationFile("stereo", cams, stereo=StereoExtrinsics(rig.R, rig.T, np.eye(3), np.eye(3)))
    back = load_calibration(write_calibration(tmp_path / "stereo.json", st_cal))
    left, right = back.stereo_camera_infos((0.05, 0.10, 0.55), 0.0)
    assert np.linalg.norm(np.subtract(left.mount_m, right.mount_m)) == pytest.approx(0.2, abs=1e-9)
    assert right.mount_m[1] == pytest.approx(0.10 - 0.2, abs=1e-3)  # the right camera sits to the right (-y)


def test_malformed_calibration_files_are_refused(tmp_path: Path) -> None:
    with pytest.raises(CalibrationError, match="no such calibration file"):
        load_calibration(tmp_path / "none.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("%YAML:1.0\n---\nformat: something-else\nversion: 1\n")
    with pytest.raises(CalibrationError, match="format is 'something-else'"):
        load_calibration(bad)
    bad.write_text("%YAML:1.0\n---\nformat: target-tracker-calibration\nversion: 1\nkind: intrinsics\n")
    with pytest.raises(CalibrationError, match="missing key 'cameras'"):
        load_calibration(bad)


# ------------------------------------------------------------------------------------------------ --images
def test_images_folder_round_trip_through_the_cli(tmp_path: Path, capsys) -> None:
    vs = intrinsic_views(8, seed=9)
    write_views(tmp_path / "views", vs.as_input())
    assert sorted(p.name for p in (tmp_path / "views").glob("*.png"))[0] == "view_000.png"
    code = main(["calibrate", "intrinsics", "--images", str(tmp_path / "views"), "--json", "--quiet",
                 "--out", str(tmp_path / "intr.yaml")])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    direct, _ = calibrate("intrinsics", vs.as_input())
    assert out["estimate"] == pytest.approx(direct["estimate"], rel=1e-9)  # lossless PNG: the same numbers
    assert out["truth"] == pytest.approx(direct["truth"])  # from truth.json
    assert "reprojection_px" in out and load_calibration(tmp_path / "intr.yaml").kind == "intrinsics"


def test_camera_laser_cli_json_and_saved_views(tmp_path: Path, capsys) -> None:
    out_file = tmp_path / "cl.json"
    assert main(["calibrate", "camera-laser", "--views", "7", "--seed", "3", "--json", "--quiet",
                 "--out", str(out_file), "--save-views", str(tmp_path / "views")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert {"reprojection_px", "rotation_err_deg", "translation_err_mm", "point_plane_mm"} <= set(out)
    assert out["rotation_err_deg"] < 3.0 and out["point_plane_mm"] < 15.0
    assert (tmp_path / "views" / "scans.json").is_file() and (tmp_path / "views" / "truth.json").is_file()
    cal = load_calibration(out_file)
    assert cal.kind == "camera-laser" and cal.camera_to_laser is not None
    p_cam = np.array([[0.1, -0.2, 2.0]])
    assert np.allclose(cal.camera_to_laser.laser_to_camera(cal.camera_to_laser.camera_to_laser(p_cam)), p_cam)


def test_camera_laser_folder_with_scans_round_trips(tmp_path: Path) -> None:
    vs = camera_laser_views(8, seed=2)
    write_views(tmp_path, vs.as_input())
    doc = json.loads((tmp_path / "scans.json").read_text())
    assert doc["format"] == "target-tracker-laser-scans" and len(doc["views"][0]["ranges"]) == 1081
    views = read_views(tmp_path, "camera-laser")
    assert views.names == vs.names and np.allclose(views.scans[3], vs.scans[3], atol=1e-6)
    out, _ = calibrate("camera-laser", views)
    direct, _ = calibrate("camera-laser", vs.as_input())
    assert out["rotation_err_deg"] == pytest.approx(direct["rotation_err_deg"], rel=1e-3)
    assert out["point_plane_mm"] == pytest.approx(direct["point_plane_mm"], rel=1e-3)


def test_stereo_folder_pairs_left_and_right(tmp_path: Path) -> None:
    vs = stereo_views(2, seed=1)
    write_views(tmp_path, vs.as_input())
    views = read_views(tmp_path, "stereo")
    assert views.names == ["000", "001"] and np.array_equal(views.right_images[1], vs.right_images[1])
    (tmp_path / "right_001.png").unlink()
    with pytest.raises(CalibrationError, match="without their other half: right_001"):
        read_views(tmp_path, "stereo")


# ------------------------------------------------------------------------------------------------ refusals
def test_too_few_views_is_refused(capsys) -> None:
    assert main(["calibrate", "intrinsics", "--views", "3", "--quiet"]) == 2
    assert "--views 3: intrinsics needs at least 5 views" in capsys.readouterr().err


def test_boards_not_found_are_named(tmp_path: Path, capsys) -> None:
    vs = intrinsic_views(5, seed=1)
    write_views(tmp_path, vs.as_input())
    rng = np.random.default_rng(0)
    for k in (1, 3):
        cv2.imwrite(str(tmp_path / f"view_{k:03d}.png"), rng.integers(0, 255, (240, 320), dtype=np.uint8))
    assert main(["calibrate", "intrinsics", "--images", str(tmp_path), "--quiet", "--out",
                 str(tmp_path / "c.yaml")]) == 2
    err = capsys.readouterr().err
    assert "found the board in 3 of 5 views; at least 5 are needed" in err
    assert "no board found in: view_001.png, view_003.png" in err


def test_parallel_boards_are_refused_as_degenerate() -> None:
    vs = intrinsic_views(6, seed=2, poses=PoseRange(distance_m=(1.3, 2.6), tilt_deg=0.0, roll_deg=0.0))
    with pytest.raises(CalibrationError, match="degenerate poses: the board normals of all 6 views lie within"):
        calibrate("intrinsics", vs.as_input())
    names, pts = _detect(vs.images, vs.names)
    with pytest.raises(CalibrationError, match="degenerate poses"):
        calibrate_intrinsics(pts, THESIS_BOARD, (320, 240), names)


def test_camera_laser_refuses_normals_that_miss_a_direction() -> None:
    # boards turned about the camera's y axis only: normals in the x-z plane, none with a y component
    planes = [board_plane(Rotation.from_euler("y", a, degrees=True).as_matrix(), np.array([0.0, 0.0, 2.0]))
              for a in (-30, -15, 0, 15, 30)]
    with pytest.raises(CalibrationError, match="do not span three directions"):
        check_planes(planes)


def test_mismatched_image_sizes_are_refused(tmp_path: Path) -> None:
    vs = intrinsic_views(2, seed=1)
    write_views(tmp_path, vs.as_input())
    cv2.imwrite(str(tmp_path / "view_001.png"), cv2.resize(vs.images[1], (160, 120)))
    with pytest.raises(CalibrationError, match="view_001.png: 160x120 pixels, but view_000.png is 320x240"):
        read_views(tmp_path, "intrinsics")


def test_camera_laser_folder_needs_scans(tmp_path: Path) -> None:
    write_views(tmp_path, intrinsic_views(1, seed=1).as_input())
    with pytest.raises(CalibrationError, match="need scans.json"):
        read_views(tmp_path, "camera-laser")


def test_board_class_is_not_square_specific() -> None:
    """Another board (even x odd squares) renders and is found too: nothing assumes the thesis's board."""
    b = Board(squares_x=8, squares_y=7, square_m=0.04)
    vs = intrinsic_views(2, seed=3, board=b)
    c, _ = detect_corners(vs.images[0], b)
    assert c is not None and c.shape == (42, 2)
