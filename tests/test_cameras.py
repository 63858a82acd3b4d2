"""Camera models (perception.cameras): pinhole and Mei omnidirectional projection, mounting, world projection."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.cameras import (
    OmniCamera,
    PinholeCamera,
    body_to_world,
    camera_from_info,
    mount_rotation,
    project_world,
    world_to_optical,
)
from perception.frames import CameraInfo

FAST = settings(max_examples=200, deadline=None)
STEREO_MOUNT = (0.05, 0.0315, 0.40)
OMNI_MOUNT = (0.0, 0.0, 0.75)


def angle_deg(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angle between rows of a and b in degrees, accurate for tiny angles (atan2 of cross and dot)."""
    a = np.atleast_2d(a)
    b = np.atleast_2d(b)
    cross = np.linalg.norm(np.cross(a, b), axis=1)
    dot = np.sum(a * b, axis=1)
    return np.degrees(np.arctan2(cross, dot))


pinholes = st.builds(
    PinholeCamera.from_hfov,
    st.integers(16, 1280), st.integers(16, 960), st.floats(20.0, 150.0),
)


def omni_ring(xi: float = 0.95, elev=(-55.0, 25.0), w: int = 640, h: int = 480) -> OmniCamera:
    return OmniCamera.ring(w, h, xi, elev)


ring_limits = st.tuples(st.floats(0.6, 1.0), st.floats(-70.0, -20.0), st.floats(5.0, 35.0))  # xi, inner, outer


# ------------------------------------------------------------------------------------------------ pinhole


@FAST
@given(cam=pinholes, fu=st.floats(0.0, 1.0), fv=st.floats(0.0, 1.0))
def test_pinhole_project_lift_round_trip(cam: PinholeCamera, fu: float, fv: float) -> None:
    uv = np.array([[-0.5 + fu * cam.width, -0.5 + fv * cam.height]])
    ray = cam.lift(uv)
    assert np.linalg.norm(ray) == pytest.approx(1.0, abs=1e-12)
    assert ray[0, 2] > 0
    back, valid = cam.project(ray)
    assert valid.all()
    np.testing.assert_allclose(back, uv, atol=1e-9)
    # and any point along the ray projects to the same pixel
    np.testing.assert_allclose(cam.project(ray * 7.3)[0], uv, atol=1e-9)


def test_pinhole_round_trip_over_whole_image() -> None:
    cam = PinholeCamera.from_hfov(640, 480, 90.0)
    vv, uu = np.mgrid[0:480, 0:640]
    uv = np.stack([uu.ravel(), vv.ravel()], axis=1).astype(np.float64)
    back, valid = cam.project(cam.lift(uv))
    assert valid.all()
    assert np.abs(back - uv).max() < 1e-9


@FAST
@given(w=st.integers(16, 1920), h=st.integers(16, 1080), hfov=st.floats(10.0, 170.0))
def test_from_hfov_gives_requested_field_of_view(w: int, h: int, hfov: float) -> None:
    cam = PinholeCamera.from_hfov(w, h, hfov)
    assert cam.fx == cam.fy
    assert cam.cx == (w - 1) / 2 and cam.cy == (h - 1) / 2
    edges = cam.lift(np.array([[-0.5, cam.cy], [w - 0.5, cam.cy]]))  # outer pixel edges
    axis = np.array([[0.0, 0.0, 1.0]])
    np.testing.assert_allclose(angle_deg(edges, np.vstack([axis, axis])), [hfov / 2, hfov / 2], atol=1e-9)
    assert angle_deg(edges[:1], edges[1:])[0] == pytest.approx(hfov, abs=1e-9)
    assert edges[0, 0] < 0 < edges[1, 0]  # left edge looks left (optical x right)


@FAST
@given(cam=pinholes, z=st.floats(0.01, 1e3))
def test_point_on_optical_axis_lands_on_principal_point(cam: PinholeCamera, z: float) -> None:
    uv, valid = cam.project(np.array([[0.0, 0.0, z]]))
    assert valid.all()
    np.testing.assert_allclose(uv[0], [cam.cx, cam.cy], atol=1e-12)


def test_pinhole_behind_camera_is_invalid() -> None:
    cam = PinholeCamera.from_hfov(640, 480, 90.0)
    _, valid = cam.project(np.array([[0.0, 0.0, -1.0], [1.0, 0.0, 0.0], [0.1, 0.2, 1.0]]))
    assert valid.tolist() == [False, False, True]


def test_pinhole_axes_right_and_down() -> None:
    cam = PinholeCamera.from_hfov(640, 480, 90.0)
    uv, _ = cam.project(np.array([[1.0, 0.0, 2.0], [0.0, 1.0, 2.0]]))
    assert uv[0, 0] > cam.cx and uv[0, 1] == pytest.approx(cam.cy)  # +x is right
    assert uv[1, 1] > cam.cy and uv[1, 0] == pytest.approx(cam.cx)  # +y is down


# --------------------------------------------------------------------------------------------------- omni


def ring_pixels(cam: OmniCamera, r_frac: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """Pixels at a fraction of the way from the inner to the outer ring edge, at image angle phi."""
    r_in = float(cam.radius_of_elevation(math.radians(-55.0)))
    r_out = float(cam.radius_of_elevation(math.radians(25.0)))
    r = r_in + r_frac * (r_out - r_in)
    return np.stack([cam.cx + r * np.cos(phi), cam.cy + r * np.sin(phi)], axis=1)


@FAST
@given(limits=ring_limits, r_frac=st.floats(0.0, 1.0), phi=st.floats(-math.pi, math.pi))
def test_omni_round_trip_pixels_inside_ring(limits, r_frac: float, phi: float) -> None:
    xi, lo, hi = limits
    cam = omni_ring(xi, (lo, hi))
    e_lo, e_hi = math.radians(lo), math.radians(hi)
    r_in, r_out = float(cam.radius_of_elevation(e_lo)), float(cam.radius_of_elevation(e_hi))
    r = r_in + r_frac * (r_out - r_in)
    uv = np.array([[cam.cx + r * math.cos(phi), cam.cy + r * math.sin(phi)]])
    ray = cam.lift(uv)
    assert np.linalg.norm(ray) == pytest.approx(1.0, abs=1e-12)
    back, valid = cam.project(ray)
    assert valid.all()
    assert np.abs(back - uv).max() < 1e-6
    # the ray's elevation above the horizon (optical z is down) lies within the ring's limits
    elev = math.asin(float(np.clip(-ray[0, 2], -1.0, 1.0)))
    assert e_lo - 1e-7 <= elev <= e_hi + 1e-7


@FAST
@given(xi=st.floats(0.6, 1.0), elev=st.floats(-55.0, 25.0), az=st.floats(-math.pi, math.pi))
def test_omni_lift_project_ray_angle_round_trip(xi: float, elev: float, az: float) -> None:
    cam = omni_ring(xi)
    e = math.radians(elev)
    ray = np.array([[math.cos(e) * math.cos(az), math.cos(e) * math.sin(az), -math.sin(e)]])
    uv, valid = cam.project(ray * 3.7)
    assert valid.all()
    back = cam.lift(uv)
    assert angle_deg(back, ray)[0] < 1e-5
    np.testing.assert_allclose(cam.project(back)[0], uv, atol=1e-6)


def test_omni_round_trip_beyond_90_degrees_from_axis() -> None:
    cam = omni_ring()
    phi = np.linspace(-math.pi, math.pi, 73)
    for frac in (0.7, 0.85, 1.0):  # the outer part of the ring looks above the horizon
        uv = ring_pixels(cam, np.full_like(phi, frac), phi)
        rays = cam.lift(uv)
        from_axis = angle_deg(rays, np.tile([0.0, 0.0, 1.0], (len(rays), 1)))
        if frac == 1.0:
            assert from_axis.min() == pytest.approx(115.0, abs=1e-6)  # 25 deg above the horizon
        back, valid = cam.project(rays)
        assert valid.all()
        assert np.abs(back - uv).max() < 1e-6
    assert from_axis.min() > 90.0


def test_omni_round_trip_over_whole_ring() -> None:
    cam = omni_ring()
    r_in = float(cam.radius_of_elevation(math.radians(-55.0)))
    r_out = float(cam.radius_of_elevation(math.radians(25.0)))
    vv, uu = np.mgrid[0:cam.height, 0:cam.width].astype(np.float64)
    rho = np.hypot(uu - cam.cx, vv - cam.cy)
    inside = (rho >= r_in) & (rho <= r_out)
    uv = np.stack([uu[inside], vv[inside]], axis=1)
    rays = cam.lift(uv)
    back, valid = cam.project(rays)
    assert valid.all()
    assert np.abs(back - uv).max() < 1e-6
    # ray angle round trip: project then lift the same rays
    assert angle_deg(cam.lift(back), rays).max() < 1e-5


def test_omni_ring_outer_edge_lands_margin_inside_image() -> None:
    cam = omni_ring()
    r_out = float(cam.radius_of_elevation(math.radians(25.0)))
    assert r_out == pytest.approx(min(cam.width, cam.height) / 2 - 5.0, abs=1e-9)
    assert cam.radius_of_elevation(math.radians(-55.0)) < r_out


@FAST
@given(seed=st.integers(0, 2**32 - 1), xi=st.floats(0.3, 1.0))
def test_omni_project_agrees_with_cv2_omnidir(seed: int, xi: float) -> None:
    cam = OmniCamera(640, 480, 210.0, 205.0, 321.5, 238.25, xi)
    rng = np.random.default_rng(seed)
    pts = rng.normal(size=(50, 3)) * rng.uniform(0.2, 20.0, size=(50, 1))
    uv, valid = cam.project(pts)
    k = np.array([[cam.fx, 0.0, cam.cx], [0.0, cam.fy, cam.cy], [0.0, 0.0, 1.0]])
    ref, _ = cv2.omnidir.projectPoints(pts.reshape(1, -1, 3).astype(np.float64), np.zeros((3, 1)),
                                       np.zeros((3, 1)), k, float(xi), np.zeros((1, 4)))
    ref = ref.reshape(-1, 2)
    assert valid.sum() > 0
    np.testing.assert_allclose(uv[valid], ref[valid], rtol=1e-10, atol=1e-6)  # rtol: near-grazing rays


@FAST
@given(xi=st.floats(0.6, 1.0), elev=st.floats(-55.0, 25.0), az=st.floats(-math.pi, math.pi))
def test_radius_of_elevation_matches_project(xi: float, elev: float, az: float) -> None:
    cam = omni_ring(xi)
    e = math.radians(elev)
    ray = np.array([[math.cos(e) * math.cos(az), math.cos(e) * math.sin(az), -math.sin(e)]])
    uv, valid = cam.project(ray)
    assert valid.all()
    r = math.hypot(uv[0, 0] - cam.cx, uv[0, 1] - cam.cy)
    assert float(cam.radius_of_elevation(e)) == pytest.approx(r, abs=1e-7)
    # and the image angle is the ray's azimuth about the mirror axis
    if r > 1e-6:
        d = math.atan2(uv[0, 1] - cam.cy, uv[0, 0] - cam.cx) - az
        assert abs(math.remainder(d, 2 * math.pi)) < 1e-9


def test_radius_of_elevation_is_vectorised_and_increasing() -> None:
    cam = omni_ring()
    e = np.radians(np.linspace(-55.0, 25.0, 33))
    r = cam.radius_of_elevation(e)
    assert r.shape == e.shape
    assert np.all(np.diff(r) > 0)


def test_omni_straight_down_is_image_centre() -> None:
    cam = omni_ring()
    uv, valid = cam.project(np.array([[0.0, 0.0, 2.0]]))
    assert valid.all()
    np.testing.assert_allclose(uv[0], [cam.cx, cam.cy], atol=1e-12)


# ------------------------------------------------------------------------------------------------ mounting


@FAST
@given(model=st.sampled_from(["pinhole", "omni"]), yaw=st.floats(-10.0, 10.0))
def test_mount_rotation_is_proper_rotation(model: str, yaw: float) -> None:
    r = mount_rotation(model, yaw)
    assert r.shape == (3, 3)
    np.testing.assert_allclose(r.T @ r, np.eye(3), atol=1e-12)
    assert np.linalg.det(r) == pytest.approx(1.0, abs=1e-12)


def test_mount_rotation_pinhole_yaw0_axes() -> None:
    r = mount_rotation("pinhole", 0.0)
    np.testing.assert_allclose(r @ [0, 0, 1], [1, 0, 0], atol=1e-15)  # optical z: body forward
    np.testing.assert_allclose(r @ [1, 0, 0], [0, -1, 0], atol=1e-15)  # optical x (right): body -y
    np.testing.assert_allclose(r @ [0, 1, 0], [0, 0, -1], atol=1e-15)  # optical y (down): body -z


def test_mount_rotation_omni_yaw0_axes() -> None:
    r = mount_rotation("omni", 0.0)
    np.testing.assert_allclose(r @ [0, 0, 1], [0, 0, -1], atol=1e-15)  # mirror axis points down
    np.testing.assert_allclose(r @ [1, 0, 0], [1, 0, 0], atol=1e-15)  # image +x: yaw direction
    np.testing.assert_allclose(r @ [0, 1, 0], [0, -1, 0], atol=1e-15)  # image +y: to the right


@FAST
@given(yaw=st.floats(-math.pi, math.pi))
def test_mount_rotation_yaw_turns_the_view(yaw: float) -> None:
    fwd = [math.cos(yaw), math.sin(yaw), 0.0]
    np.testing.assert_allclose(mount_rotation("pinhole", yaw) @ [0, 0, 1], fwd, atol=1e-12)
    np.testing.assert_allclose(mount_rotation("omni", yaw) @ [1, 0, 0], fwd, atol=1e-12)
    np.testing.assert_allclose(mount_rotation("omni", yaw) @ [0, 0, 1], [0, 0, -1], atol=1e-12)
    # yaw is a rotation about body z applied after the yaw-0 mount
    rz = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
    for model in ("pinhole", "omni"):
        np.testing.assert_allclose(mount_rotation(model, yaw), rz @ mount_rotation(model, 0.0), atol=1e-12)


def test_body_to_world() -> None:
    r, t = body_to_world((1.0, 2.0, math.pi / 2))
    np.testing.assert_allclose(r @ [1, 0, 0] + t, [1.0, 3.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(t, [1.0, 2.0, 0.0])


# ------------------------------------------------------------------------------------------ project_world


def pinhole_info(yaw: float = 0.0, mount=STEREO_MOUNT) -> CameraInfo:
    return PinholeCamera.from_hfov(640, 480, 90.0).info("left", mount, yaw, "rgb", has_depth=True)


def omni_info(yaw: float = 0.0) -> CameraInfo:
    return omni_ring().info("omni", OMNI_MOUNT, yaw)


def camera_world(pose, info: CameraInfo) -> np.ndarray:
    r, t = body_to_world(pose)
    return r @ np.asarray(info.mount_m) + t


poses = st.tuples(st.floats(-20.0, 20.0), st.floats(-20.0, 20.0), st.floats(-math.pi, math.pi))


@FAST
@given(pose=poses, d=st.floats(0.3, 30.0))
def test_project_world_point_straight_ahead_is_image_centre(pose, d: float) -> None:
    info = pinhole_info()
    th = pose[2]
    p = camera_world(pose, info) + d * np.array([math.cos(th), math.sin(th), 0.0])
    uv, valid = project_world(p[None, :], pose, info)
    assert valid.all()
    np.testing.assert_allclose(uv[0], [info.cx, info.cy], atol=1e-6)
    np.testing.assert_allclose(world_to_optical(p[None, :], pose, info)[0], [0.0, 0.0, d], atol=1e-9)


@FAST
@given(pose=poses, d=st.floats(0.5, 30.0), left=st.floats(0.05, 0.9), up=st.floats(-0.9, 0.9))
def test_project_world_left_is_left_and_up_is_up(pose, d: float, left: float, up: float) -> None:
    info = pinhole_info()
    th = pose[2]
    fwd, lft = np.array([math.cos(th), math.sin(th), 0.0]), np.array([-math.sin(th), math.cos(th), 0.0])
    p = camera_world(pose, info) + d * fwd + left * d * lft + np.array([0.0, 0.0, up * d])
    uv, valid = project_world(p[None, :], pose, info)
    assert valid.all()
    assert uv[0, 0] < info.cx
    assert uv[0, 0] == pytest.approx(info.cx - info.fx * left, abs=1e-6)
    assert uv[0, 1] == pytest.approx(info.cy - info.fy * up, abs=1e-6)


def test_project_world_behind_robot_is_invalid() -> None:
    info = pinhole_info()
    _, valid = project_world(np.array([[-3.0, 0.0, 0.4]]), (0.0, 0.0, 0.0), info)
    assert not valid.any()


@FAST
@given(pose=poses, yaw=st.floats(-math.pi, math.pi), d=st.floats(0.5, 20.0))
def test_project_world_with_camera_yaw(pose, yaw: float, d: float) -> None:
    info = pinhole_info(yaw=yaw)
    a = pose[2] + yaw
    p = camera_world(pose, info) + d * np.array([math.cos(a), math.sin(a), 0.0])
    uv, valid = project_world(p[None, :], pose, info)
    assert valid.all()
    np.testing.assert_allclose(uv[0], [info.cx, info.cy], atol=1e-6)


@FAST
@given(pose=poses, yaw=st.floats(-math.pi, math.pi), rel=st.floats(-math.pi, math.pi), d=st.floats(0.5, 20.0))
def test_project_world_omni_azimuth(pose, yaw: float, rel: float, d: float) -> None:
    """A point at body bearing ``rel`` (left positive) at the camera's height lands on the horizon circle at
    image angle yaw - rel (image +x is the yaw direction, image +y the robot's right)."""
    info = omni_info(yaw)
    cam = camera_from_info(info)
    a = pose[2] + rel
    p = camera_world(pose, info) + d * np.array([math.cos(a), math.sin(a), 0.0])
    uv, valid = project_world(p[None, :], pose, info)
    assert valid.all()
    dx, dy = uv[0, 0] - info.cx, uv[0, 1] - info.cy
    assert math.hypot(dx, dy) == pytest.approx(float(cam.radius_of_elevation(0.0)), abs=1e-6)
    assert abs(math.remainder(math.atan2(dy, dx) - (yaw - rel), 2 * math.pi)) < 1e-9


def test_project_world_omni_left_is_up_in_image() -> None:
    info = omni_info()
    pose = (2.0, 3.0, 0.3)
    th = pose[2]
    cw = camera_world(pose, info)
    ahead = cw + 2.0 * np.array([math.cos(th), math.sin(th), 0.0])
    left = cw + 2.0 * np.array([-math.sin(th), math.cos(th), 0.0])
    below = cw + np.array([0.0, 0.0, -1.0])
    uv, valid = project_world(np.stack([ahead, left, below]), pose, info)
    assert valid.all()
    assert uv[0, 0] > info.cx and uv[0, 1] == pytest.approx(info.cy, abs=1e-9)
    assert uv[1, 1] < info.cy and uv[1, 0] == pytest.approx(info.cx, abs=1e-9)
    np.testing.assert_allclose(uv[2], [info.cx, info.cy], atol=1e-9)


@pytest.mark.parametrize("info", [pinhole_info(0.4), omni_info(-1.0)], ids=["pinhole", "omni"])
def test_camera_from_info_rebuilds_the_model(info: CameraInfo) -> None:
    cam = camera_from_info(info)
    assert isinstance(cam, OmniCamera if info.model == "omni" else PinholeCamera)
    assert (cam.width, cam.height, cam.fx, cam.fy, cam.cx, cam.cy) == (info.width, info.height, info.fx, info.fy,
                                                                       info.cx, info.cy)
    if info.model == "omni":
        assert cam.xi == info.xi
