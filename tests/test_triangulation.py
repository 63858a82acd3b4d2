"""Pixel rays and two-ray triangulation (perception.triangulation; TMF eq. 1, 2, 4, 5 as corrected)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

from perception.cameras import (
    OmniCamera,
    PinholeCamera,
    body_to_world,
    mount_rotation,
    project_world,
)
from perception.triangulation import (
    Ray,
    parabolic_mirror_ray,
    pixel_ray,
    relative_pose,
    transform_ray,
    triangulate,
)

FAST = settings(max_examples=100, deadline=None)

poses = st.tuples(st.floats(-20.0, 20.0), st.floats(-20.0, 20.0), st.floats(-math.pi, math.pi))
unit_floats = st.floats(-1.0, 1.0)


def line_distance(ray: Ray, p: np.ndarray) -> float:
    w = p - ray.origin
    return float(np.linalg.norm(w - (w @ ray.direction) * ray.direction))


def camera_centre_and_rotation(info, pose) -> tuple[np.ndarray, np.ndarray]:
    r_wb, t_wb = body_to_world(pose)
    return r_wb @ np.asarray(info.mount_m) + t_wb, r_wb @ mount_rotation(info.model, info.yaw_rad)


def world_point(info, pose, direction_opt: np.ndarray, depth: float) -> np.ndarray:
    c, r_wo = camera_centre_and_rotation(info, pose)
    return c + r_wo @ (depth * direction_opt / np.linalg.norm(direction_opt))


# --- pixel_ray -------------------------------------------------------------------------------------------


@FAST
@given(pose=poses, yaw=st.floats(-math.pi, math.pi), hfov=st.floats(30.0, 120.0),
       tx=st.floats(-0.9, 0.9), ty=st.floats(-0.9, 0.9), depth=st.floats(0.2, 30.0),
       mount=st.tuples(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.floats(0.1, 1.5)))
def test_pinhole_pixel_ray_passes_through_projected_point(pose, yaw, hfov, tx, ty, depth, mount):
    cam = PinholeCamera.from_hfov(640, 480, hfov)
    info = cam.info("left", mount, yaw, "thermal")
    half = math.tan(math.radians(hfov) / 2.0)
    p = world_point(info, pose, np.array([tx * half, ty * half * 0.75, 1.0]), depth)
    uv, valid = project_world(p[None], pose, info)
    assert valid[0]
    ray = pixel_ray(uv[0, 0], uv[0, 1], info, pose)
    assert abs(np.linalg.norm(ray.direction) - 1.0) < 1e-12
    assert line_distance(ray, p) < 1e-9
    assert (p - ray.origin) @ ray.direction > 0  # in front, not behind
    assert np.allclose(ray.origin, camera_centre_and_rotation(info, pose)[0], atol=1e-12)


@FAST
@given(pose=poses, yaw=st.floats(-math.pi, math.pi), xi=st.floats(0.6, 1.0), frac=st.floats(0.0, 1.0),
       az=st.floats(-math.pi, math.pi), depth=st.floats(0.2, 30.0))
def test_omni_pixel_ray_passes_through_projected_point_including_beyond_90_degrees(pose, yaw, xi, frac, az, depth):
    cam = OmniCamera.ring(640, 480, xi, (-55.0, 25.0))
    info = cam.info("omni", (0.02, -0.01, 0.75), yaw)
    theta_max = math.acos(-xi) - 0.1  # Mei's model sees rays with s_z > -xi
    theta = frac * theta_max
    d = np.array([math.sin(theta) * math.cos(az), math.sin(theta) * math.sin(az), math.cos(theta)])
    p = world_point(info, pose, d, depth)
    uv, valid = project_world(p[None], pose, info)
    assert valid[0]
    ray = pixel_ray(uv[0, 0], uv[0, 1], info, pose)
    assert line_distance(ray, p) < 1e-9
    assert (p - ray.origin) @ ray.direction > 0


@FAST
@given(pose=poses, az=st.floats(-math.pi, math.pi), elev=st.floats(1.0, 25.0), dist=st.floats(0.5, 15.0))
def test_omni_ray_above_the_horizon_is_more_than_90_degrees_off_the_axis(pose, az, elev, dist):
    """A head above the omni camera (mounted looking down its mirror axis) lies beyond 90 degrees of the axis."""
    cam = OmniCamera.ring(640, 480, 0.95, (-55.0, 25.0))
    info = cam.info("omni", (0.0, 0.0, 0.75), 0.3)
    c, r_wo = camera_centre_and_rotation(info, pose)
    e = math.radians(elev)
    p = c + dist * np.array([math.cos(e) * math.cos(az), math.cos(e) * math.sin(az), math.sin(e)])
    uv, valid = project_world(p[None], pose, info)
    assert valid[0]
    ray = pixel_ray(uv[0, 0], uv[0, 1], info, pose)
    axis_w = r_wo[:, 2]
    assert math.degrees(math.acos(ray.direction @ axis_w)) > 90.0
    assert line_distance(ray, p) < 1e-9


# --- parabolic mirror (eq. 1) ------------------------------------------------------------------------------


@FAST
@given(b=st.floats(0.01, 10.0), f=st.floats(50.0, 800.0), aspect=st.floats(0.8, 1.25),
       u=st.floats(-2000.0, 2000.0), v=st.floats(-2000.0, 2000.0))
def test_parabolic_mirror_ray_is_the_mei_lift_with_xi_one(b, f, aspect, u, v):
    """Correspondence: x_m = b (u - cx)/fx, y_m = b (v - cy)/fy and the mirror z axis is Mei's -z."""
    cam = OmniCamera(640, 480, f, f * aspect, 319.5, 239.5, 1.0)
    mei = cam.lift(np.array([[u, v]]))[0]
    x_m, y_m = b * (u - cam.cx) / cam.fx, b * (v - cam.cy) / cam.fy
    ray = parabolic_mirror_ray(x_m, y_m, b)
    assert np.allclose(ray, mei * np.array([1.0, 1.0, -1.0]), atol=1e-12)


def test_parabolic_mirror_geometry():
    b = 0.4
    assert np.allclose(parabolic_mirror_ray(0.0, 0.0, b), [0.0, 0.0, -1.0])  # vertex at (0, 0, -b/2)
    assert np.allclose(parabolic_mirror_ray(b, 0.0, b), [1.0, 0.0, 0.0])  # horizon at radius b
    # the origin is the focus: every mirror point is as far from it as from the directrix z = -b
    for x, y in [(0.1, 0.3), (1.0, -2.0), (0.0, 5.0)]:
        z = (x * x + y * y) / (2 * b) - b / 2
        assert math.isclose(math.sqrt(x * x + y * y + z * z), z + b, rel_tol=1e-12)
    with pytest.raises(ValueError):
        parabolic_mirror_ray(0.1, 0.1, 0.0)


# --- relative pose and ray transform (eq. 2) -----------------------------------------------------------------


@FAST
@given(pa=poses, pb=poses, p=st.tuples(st.floats(-5, 5), st.floats(-5, 5), st.floats(-1, 2)))
def test_relative_pose_maps_b_body_points_into_a_body_frame(pa, pb, p):
    r, t = relative_pose(pa, pb)
    r_a, t_a = body_to_world(pa)
    r_b, t_b = body_to_world(pb)
    p = np.array(p)
    assert np.allclose(r_a @ (r @ p + t) + t_a, r_b @ p + t_b, atol=1e-9)
    assert np.allclose(r.T @ r, np.eye(3), atol=1e-12)


@FAST
@given(pa=poses, pb=poses, u=st.floats(0, 639), v=st.floats(0, 479))
def test_transform_ray_brings_stereo_ray_into_od_robot_frame(pa, pb, u, v):
    info = PinholeCamera.from_hfov(640, 480, 50.0).info("ir_left", (0.05, 0.06, 0.4), 0.1, "thermal")
    world = pixel_ray(u, v, info, pb)
    in_b = pixel_ray(u, v, info, (0.0, 0.0, 0.0))
    in_a = transform_ray(in_b, *relative_pose(pa, pb))
    back = transform_ray(in_a, *body_to_world(pa))
    assert np.allclose(back.origin, world.origin, atol=1e-9)
    assert np.allclose(back.direction, world.direction, atol=1e-12)


def test_od_and_stereo_robots_triangulate_the_target_in_the_od_robot_frame():
    """TMF Fig. 5/8: O-D ray on robot A, left stereo ray on robot B brought into A's frame by (R_s, t_s)."""
    omni = OmniCamera.ring(640, 480, 0.95, (-55.0, 25.0)).info("omni", (0.0, 0.0, 0.75), 0.0)
    left = PinholeCamera.from_hfov(640, 480, 50.0).info("ir_left", (0.05, 0.06, 0.4), 0.0, "thermal")
    pose_a, pose_b = (0.0, 0.0, 0.3), (1.5, -2.0, 1.4)
    target = np.array([2.5, 1.5, 1.2])
    uv_a, ok_a = project_world(target[None], pose_a, omni)
    uv_b, ok_b = project_world(target[None], pose_b, left)
    assert ok_a[0] and ok_b[0]
    ray_a = pixel_ray(*uv_a[0], omni, (0.0, 0.0, 0.0))
    ray_b = transform_ray(pixel_ray(*uv_b[0], left, (0.0, 0.0, 0.0)), *relative_pose(pose_a, pose_b))
    tri = triangulate(ray_a, ray_b)
    assert tri.valid and tri.reason == "ok"
    r_a, t_a = body_to_world(pose_a)
    assert np.allclose(r_a @ tri.point + t_a, target, atol=1e-9)
    assert tri.gap_m < 1e-9


# --- triangulate (eq. 4-5 corrected) ---------------------------------------------------------------------------


vec = st.tuples(st.floats(-10, 10), st.floats(-10, 10), st.floats(-10, 10)).map(np.array)


@FAST
@given(c1=vec, c2=vec, x=vec)
def test_two_rays_through_a_point_give_it_back(c1, c2, x):
    d1, d2 = x - c1, x - c2
    assume(np.linalg.norm(d1) > 0.1 and np.linalg.norm(d2) > 0.1)
    cosang = abs(d1 @ d2) / (np.linalg.norm(d1) * np.linalg.norm(d2))
    assume(cosang < math.cos(math.radians(5.0)))
    tri = triangulate(Ray(c1, d1), Ray(c2, d2))
    assert tri.valid and tri.reason == "ok"
    assert np.allclose(tri.point, x, atol=1e-9)
    assert tri.gap_m < 1e-9
    assert math.isclose(tri.u, np.linalg.norm(d1), rel_tol=1e-9)
    assert math.isclose(tri.v, np.linalg.norm(d2), rel_tol=1e-9)


def _unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v)


@FAST
@given(f=vec, n=vec, a1=st.floats(-math.pi, math.pi), a2=st.floats(-math.pi, math.pi),
       gap=st.floats(0.0, 0.25), s1=st.floats(0.5, 20.0), s2=st.floats(0.5, 20.0))
def test_skew_rays_give_midpoint_of_common_perpendicular(f, n, a1, a2, gap, s1, s2):
    assume(np.linalg.norm(n) > 0.1)
    assume(abs(math.sin(a1 - a2)) > math.sin(math.radians(5.0)))
    n = _unit(n)
    e1 = _unit(np.cross(n, [1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.cross(n, [0.0, 1.0, 0.0]))
    e2 = np.cross(n, e1)
    d1 = math.cos(a1) * e1 + math.sin(a1) * e2  # both directions perpendicular to n
    d2 = math.cos(a2) * e1 + math.sin(a2) * e2
    foot1, foot2 = f, f + gap * n
    tri = triangulate(Ray(foot1 - s1 * d1, d1), Ray(foot2 - s2 * d2, d2))
    assert tri.valid
    assert np.allclose(tri.point, f + 0.5 * gap * n, atol=1e-9)
    assert math.isclose(tri.gap_m, gap, abs_tol=1e-9)
    assert math.isclose(tri.u, s1, rel_tol=1e-9, abs_tol=1e-9)
    assert math.isclose(tri.v, s2, rel_tol=1e-9, abs_tol=1e-9)


def test_skew_rays_agree_with_numerical_minimisation():
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(30):
        c1, c2 = rng.uniform(-3, 3, 3), rng.uniform(-3, 3, 3)
        target = rng.uniform(-3, 3, 3) + np.array([0.0, 0.0, 6.0])
        r1 = Ray(c1, target - c1 + rng.normal(0, 0.05, 3))
        r2 = Ray(c2, target - c2 + rng.normal(0, 0.05, 3))
        tri = triangulate(r1, r2, max_gap_m=10.0, min_angle_deg=5.0)
        if not tri.valid:
            continue

        def cost(uv, r1=r1, r2=r2):
            diff = r1.at(uv[0]) - r2.at(uv[1])
            return float(diff @ diff)

        ref = minimize(cost, x0=[1.0, 1.0], method="BFGS", options={"gtol": 1e-12})
        p1, p2 = r1.at(ref.x[0]), r2.at(ref.x[1])
        assert np.allclose([tri.u, tri.v], ref.x, atol=1e-5)
        assert np.allclose(tri.point, (p1 + p2) / 2, atol=1e-5)
        assert math.isclose(tri.gap_m, float(np.linalg.norm(p1 - p2)), abs_tol=1e-6)
        checked += 1
    assert checked >= 20


def test_parallel_and_near_parallel_rays_are_rejected():
    d = np.array([1.0, 0.2, 0.0])
    for d2 in (d, -d, d + np.array([0.0, 0.0, 1e-9])):
        tri = triangulate(Ray([0, 0, 0], d), Ray([0, 1, 0], d2))
        assert not tri.valid and tri.reason == "parallel" and tri.point is None
        assert math.isnan(tri.gap_m)
    # 1 degree apart: below the default 2-degree limit, accepted when the limit is lowered
    rot = math.radians(1.0)
    r1 = Ray([0, 0, 0], [1, 0, 0])
    r2 = Ray([0, -1, 0], [math.cos(rot), math.sin(rot), 0])
    assert triangulate(r1, r2).reason == "parallel"
    loose = triangulate(r1, r2, min_angle_deg=0.5)
    assert loose.valid and np.allclose(loose.point, [1 / math.tan(rot), 0, 0], atol=1e-6)


def test_point_behind_a_camera_is_rejected():
    x = np.array([2.0, 2.0, 1.0])
    c1, c2 = np.array([0.0, 0.0, 1.0]), np.array([4.0, 0.0, 1.0])
    ok = triangulate(Ray(c1, x - c1), Ray(c2, x - c2))
    assert ok.valid
    behind1 = triangulate(Ray(c1, c1 - x), Ray(c2, x - c2))
    assert not behind1.valid and behind1.reason == "behind_camera" and behind1.point is None and behind1.u < 0
    behind2 = triangulate(Ray(c1, x - c1), Ray(c2, c2 - x))
    assert not behind2.valid and behind2.reason == "behind_camera" and behind2.v < 0


def test_large_gap_is_rejected_but_reported():
    r1 = Ray([0, 0, 0], [1, 0, 0])
    r2 = Ray([3, -2, 0.5], [0, 1, 0])  # common perpendicular along z, length 0.5
    tri = triangulate(r1, r2)
    assert not tri.valid and tri.reason == "gap" and tri.point is None
    assert math.isclose(tri.gap_m, 0.5, abs_tol=1e-12)
    accepted = triangulate(r1, r2, max_gap_m=0.6)
    assert accepted.valid and np.allclose(accepted.point, [3, 0, 0.25])


def test_ray_normalises_and_validates():
    r = Ray([1, 2, 3], [0, 0, 2])
    assert np.allclose(r.direction, [0, 0, 1]) and r.origin.dtype == np.float64
    with pytest.raises(ValueError):
        Ray([0, 0, 0], [0, 0, 0])
    with pytest.raises(ValueError):
        Ray([0, 0], [1, 0, 0])
    with pytest.raises(ValueError):
        Ray([0, 0, np.nan], [1, 0, 0])
    with pytest.raises(ValueError):
        triangulate(r, Ray([0, 0, 0], [1, 0, 0]), max_gap_m=-1.0)


def test_pixel_outside_a_hyperbolic_mirror_image_is_refused():
    info = OmniCamera(640, 480, 200.0, 200.0, 319.5, 239.5, 1.5).info("omni", (0.0, 0.0, 0.75), 0.0)
    pixel_ray(319.5 + 50.0, 239.5, info, (0.0, 0.0, 0.0))  # inside the mirror's image: fine
    with pytest.raises(ValueError, match="does not lift"):
        pixel_ray(319.5 + 200.0, 239.5, info, (0.0, 0.0, 0.0))  # 1 + (1 - xi^2) r^2 < 0
