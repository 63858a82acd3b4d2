"""Box depth statistic and the pixel -> camera -> body -> world chain (Luo eq. 3-5) with its covariance."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.cameras import OmniCamera, PinholeCamera, mount_rotation, project_world, world_to_optical
from perception.projection import (
    MIN_DEPTH_STD_M,
    DepthSample,
    body_to_world_point,
    box_centre,
    box_depth,
    camera_to_body,
    pixel_to_camera,
    project_box,
    projection_jacobian,
)

CAM = PinholeCamera.from_hfov(640, 480, 90.0)
INFO = CAM.info("left", (0.05, 0.0315, 0.40), 0.0, "rgb", has_depth=True)

poses = st.tuples(st.floats(-20, 20), st.floats(-20, 20), st.floats(-math.pi, math.pi))
mounts = st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(0.1, 1.0))
yaws = st.floats(-math.pi, math.pi)
pixels = st.tuples(st.floats(0, 639), st.floats(0, 479))
depths = st.floats(0.2, 15.0)


def info_for(mount, yaw: float, cam: PinholeCamera = CAM):
    return cam.info("left", mount, yaw, "rgb", has_depth=True)


def optical_to_world(p_opt: np.ndarray, pose, info) -> np.ndarray:
    """Independent path through perception.cameras (optical frame, OpenCV convention) to the world."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    r_wb = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return r_wb @ (mount_rotation("pinhole", info.yaw_rad) @ p_opt + np.asarray(info.mount_m)) + \
        np.array([pose[0], pose[1], 0.0])


# -- eq. 3-5 -----------------------------------------------------------------------------------------------------
def test_eq4_camera_frame_with_erratum():
    info = PinholeCamera(640, 480, 500.0, 400.0, 320.0, 240.0).info("c", (0, 0, 0), 0.0, "rgb")
    # right of and above the centre: y (left) negative, z (up) positive; x is the depth itself
    p = pixel_to_camera(420.0, 140.0, 2.0, info)
    np.testing.assert_allclose(p, [2.0, -100.0 * 2.0 / 500.0, 100.0 * 2.0 / 400.0])
    np.testing.assert_allclose(pixel_to_camera(320.0, 240.0, 3.0, info), [3.0, 0.0, 0.0])


def test_mount_and_pose_transforms():
    info = CAM.info("side", (0.1, 0.2, 0.5), math.pi / 2, "rgb")  # looking left
    np.testing.assert_allclose(camera_to_body([1.0, 0.0, 0.0], info), [0.1, 1.2, 0.5], atol=1e-12)
    np.testing.assert_allclose(body_to_world_point([1.0, 0.0, 0.3], (2.0, 3.0, math.pi / 2)), [2.0, 4.0, 0.3],
                               atol=1e-12)


def test_omni_is_refused():
    omni = OmniCamera.ring(640, 480, 0.95, (-55.0, 25.0)).info("omni", (0, 0, 0.75), 0.0)
    with pytest.raises(ValueError, match="pinhole"):
        pixel_to_camera(10.0, 10.0, 1.0, omni)


@settings(max_examples=150, deadline=None)
@given(poses, mounts, yaws, pixels, depths)
def test_round_trip_against_project_world(pose, mount, yaw, px, d):
    info = info_for(mount, yaw)
    u, v = px
    world = optical_to_world(np.array([(u - info.cx) / info.fx * d, (v - info.cy) / info.fy * d, d]), pose, info)
    uv, valid = project_world(world[None, :], pose, info)
    assert valid[0]
    true_depth = float(world_to_optical(world[None, :], pose, info)[0, 2])
    back = body_to_world_point(camera_to_body(pixel_to_camera(uv[0, 0], uv[0, 1], true_depth, info), info), pose)
    np.testing.assert_allclose(back, world, rtol=0, atol=1e-9)
    # and through project_box, with a box centred on that pixel
    w, h = 40.0, 90.0
    box = (uv[0, 0] - (w - 1) / 2, uv[0, 1] - (h - 1) / 2, w, h)
    est = project_box(box, DepthSample(true_depth, 0.05, 100, 1.0), info, pose)
    np.testing.assert_allclose(est.xy, world[:2], rtol=0, atol=1e-9)
    assert est.z_m == pytest.approx(world[2], abs=1e-9)
    rel = world[:2] - np.asarray(pose[:2])
    assert est.range_m == pytest.approx(float(np.hypot(*rel)), abs=1e-9)
    bearing = math.atan2(rel[1], rel[0]) - pose[2]
    assert math.remainder(est.bearing_rad - bearing, 2 * math.pi) == pytest.approx(0.0, abs=1e-9)


@settings(max_examples=100, deadline=None)
@given(poses, mounts, yaws, st.floats(-0.6, 0.6), st.floats(0.5, 10.0), st.floats(0.05, 0.4), st.floats(0.2, 1.6))
def test_surface_offset_recovers_the_axis(pose, mount, yaw, rel_bearing, dist, radius, height):
    """An upright body of radius r: the depth sees the near surface, the offset recovers the axis."""
    info = info_for(mount, yaw)
    cam_w = optical_to_world(np.zeros(3), pose, info)
    heading = pose[2] + yaw + rel_bearing
    axis = cam_w[:2] + (dist + radius) * np.array([math.cos(heading), math.sin(heading)])
    surface = np.array([*(cam_w[:2] + dist * np.array([math.cos(heading), math.sin(heading)])), height])
    uv, valid = project_world(surface[None, :], pose, info)
    assert valid[0]
    d = float(world_to_optical(surface[None, :], pose, info)[0, 2])
    box = (uv[0, 0] - 9.5, uv[0, 1] - 19.5, 20.0, 40.0)
    est = project_box(box, DepthSample(d, 0.05, 100, 1.0), info, pose, surface_offset_m=radius)
    np.testing.assert_allclose(est.xy, axis, rtol=0, atol=1e-9)


def test_box_centre_convention():
    assert box_centre((10.0, 20.0, 5.0, 4.0)) == (12.0, 21.5)  # columns 10..14, rows 20..23


# -- Jacobian and covariance ------------------------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(poses, mounts, yaws, pixels, depths, st.sampled_from([0.0, 0.2]))
def test_jacobian_matches_finite_differences(pose, mount, yaw, px, d, offset):
    info = info_for(mount, yaw)
    args = np.array([px[0], px[1], d, *pose], dtype=np.float64)

    def f(a):
        return projection_jacobian(a[0], a[1], a[2], info, a[3:], offset)[0]

    _, jac = projection_jacobian(*args[:3], info, args[3:], offset)
    steps = np.array([1e-3, 1e-3, 1e-5, 1e-5, 1e-5, 1e-7])
    num = np.zeros((3, 6))
    for i in range(6):
        e = np.zeros(6)
        e[i] = steps[i]
        num[:, i] = (f(args + e) - f(args - e)) / (2 * steps[i])
    np.testing.assert_allclose(jac, num, rtol=1e-6, atol=1e-6)


def test_covariance_matches_monte_carlo():
    rng = np.random.default_rng(1)
    info = info_for((0.05, 0.03, 0.4), 0.3)
    pose = np.array([2.0, 1.0, 0.7])
    robot_cov = np.array([[0.02 ** 2, 0.0001, 0.0], [0.0001, 0.03 ** 2, 0.0], [0.0, 0.0, 0.02 ** 2]])
    u, v, d, sp, sd = 400.0, 200.0, 4.0, 3.0, 0.1
    box = (u - 19.5, v - 39.5, 40.0, 80.0)
    est = project_box(box, DepthSample(d, sd, 200, 0.9), info, pose, robot_cov, pixel_sigma_px=sp,
                      surface_offset_m=0.15)
    n = 4000
    samples = np.empty((n, 2))
    noise_pose = rng.multivariate_normal(np.zeros(3), robot_cov, n)
    noise = rng.standard_normal((n, 3)) * [sp, sp, sd]
    for i in range(n):
        samples[i] = projection_jacobian(u + noise[i, 0], v + noise[i, 1], d + noise[i, 2], info,
                                         pose + noise_pose[i], 0.15)[0][:2]
    emp = np.cov(samples.T)
    np.testing.assert_allclose(est.cov, emp, rtol=0.1, atol=2e-4)
    np.testing.assert_allclose(samples.mean(axis=0), est.xy, atol=0.01)


def test_depth_uncertainty_lies_along_the_ray_and_robot_cov_adds():
    info = info_for((0.0, 0.0, 0.4), 0.0)
    box = (info.cx - 19.5, info.cy - 39.5, 40.0, 80.0)  # straight ahead, robot heading 0: ray along world x
    est = project_box(box, DepthSample(3.0, 0.2, 100, 1.0), info, (0.0, 0.0, 0.0), pixel_sigma_px=0.0)
    np.testing.assert_allclose(est.cov, [[0.04, 0.0], [0.0, 0.0]], atol=1e-12)
    # pure translation uncertainty of the robot adds as it is; heading uncertainty swings the point sideways
    rc = np.diag([0.01, 0.02, 0.001])
    est2 = project_box(box, DepthSample(3.0, 0.2, 100, 1.0), info, (0.0, 0.0, 0.0), rc, pixel_sigma_px=0.0)
    np.testing.assert_allclose(est2.cov, [[0.05, 0.0], [0.0, 0.02 + 9.0 * 0.001]], atol=1e-12)


# -- box depth ---------------------------------------------------------------------------------------------------
def test_box_depth_uses_inner_part_and_rejects_invalid():
    depth = np.full((480, 640), 9.0, np.float32)  # background
    depth[100:300, 200:300] = 2.0  # the target's box
    depth[150:250, 225:275] = 2.0  # inner half: same, but poisoned below
    inner = depth[150:250, 225:275]
    inner[::3, :] = np.nan
    inner[1::7, :] = 0.0
    inner[2::11, :] = np.inf
    inner[:, ::9] = 50.0  # beyond max_m
    inner[:, 1::13] = 0.05  # below min_m
    s = box_depth(depth, (200, 100, 100, 200))
    assert s is not None
    assert s.depth_m == 2.0
    assert s.std_m == MIN_DEPTH_STD_M
    assert 0 < s.n_valid < 100 * 50
    assert s.valid_fraction == pytest.approx(s.n_valid / (100 * 50))


def test_box_depth_robust_to_outliers_and_spread_from_mad():
    rng = np.random.default_rng(0)
    depth = (3.0 + 0.1 * rng.standard_normal((200, 200))).astype(np.float32)
    mask = rng.random((200, 200)) < 0.3
    depth[mask] = 9.0  # 30 % background leaking through
    s = box_depth(depth, (0, 0, 200, 200), inner=1.0)
    assert s.depth_m == pytest.approx(3.0, abs=0.01)  # the background behind the target is left out
    assert s.std_m == pytest.approx(0.1, rel=0.15)


def test_stereo_spread_grows_with_z_squared():
    rng = np.random.default_rng(2)
    k = 0.15 / (320.0 * 0.063)  # disparity_noise_px / (f B) of the simulated ZED
    out = []
    for z in (2.0, 4.0):
        depth = (z + z * z * k * rng.standard_normal((100, 100))).astype(np.float32)
        out.append(box_depth(depth, (0, 0, 100, 100)).std_m)
        assert out[-1] == pytest.approx(z * z * k, rel=0.1)
    assert out[1] / out[0] == pytest.approx(4.0, rel=0.15)


def test_box_depth_none_when_too_few_and_clipped_boxes():
    depth = np.full((480, 640), np.nan, np.float32)
    depth[0:5, 0:3] = 1.5
    assert box_depth(depth, (0, 0, 12, 20)) is None  # 3x5 = 15 valid... only inside the inner part: fewer
    assert box_depth(depth, (-6, -10, 12, 20), min_valid=5).depth_m == 1.5  # half outside the image
    assert box_depth(depth, (700, 10, 20, 20)) is None  # outside
    assert box_depth(depth, (10, 10, 0, 20)) is None  # empty
    assert box_depth(None, (10, 10, 20, 20)) is None


def test_box_depth_reads_only_the_inner_part_of_the_box():
    """Only the box's inner slice is read, never the rest of the frame (its cost, against full-frame work, is
    in ``python -m bench.bench_depth``)."""
    depth = np.random.default_rng(0).uniform(0.5, 8.0, (480, 640)).astype(np.float32)
    box = (100.0, 50.0, 300.0, 400.0)  # inner half: rows 150-350, columns 175-325
    inner = (slice(150, 350), slice(175, 325))
    before = depth.copy()
    s = box_depth(depth, box)
    assert s is not None and s.n_valid == 200 * 150 and s.valid_fraction == 1.0
    np.testing.assert_array_equal(depth, before)  # the frame is left as it was
    for outside in (np.nan, 0.3, 50.0):  # nothing there, a nearer surface than any inside, a farther one
        other = np.full_like(depth, outside)
        other[inner] = depth[inner]
        assert box_depth(other, box) == s
    moved = depth.copy()
    moved[inner] += 1.0  # ... while the inner part alone decides the result
    assert box_depth(moved, box).depth_m == pytest.approx(s.depth_m + 1.0, abs=1e-5)


# -- on the simulator's rendered depth -----------------------------------------------------------------------------
def test_rendered_target_projects_to_its_position():
    from sim_fixtures.builder import build_scenario, human, tracker
    from sim_fixtures.simulator import Simulator

    sc = build_scenario(target=human([(5.0, 3.8)]), robots=[tracker((1.0, 3.0, 0.1))], duration_s=1.0)
    sim = Simulator(sc)
    b = sim.reset()["tracker"]
    info = sim.camera_infos()["tracker"]["left"]
    truth = next(x for x in b.truth.boxes["left"] if x.actor == "target")
    s = box_depth(b.depth, truth.box)
    assert s is not None and s.valid_fraction > 0.5
    # the person stands still facing +x: the camera sees the back of the torso, 0.11 m from the body axis
    est = project_box(truth.box, s, info, b.truth.robot_pose, np.diag([1e-4, 1e-4, 1e-4]), surface_offset_m=0.11)
    target = b.truth.actors["target"]
    err = est.xy - [target.x, target.y]
    assert np.hypot(*err) < 0.1
    assert float(err @ np.linalg.solve(est.cov, err)) < 9.21
    assert 0.5 < est.z_m < 1.6  # the box centre sits on the torso
