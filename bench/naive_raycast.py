"""Naive reference renderer: one 3-D ray per pixel, tested against every primitive, nearest hit wins.

This is the baseline the fast 2.5-D column renderer (:mod:`sim_fixtures.render`) is measured
against. It shares nothing with it but the scene (the same :class:`~sim_fixtures.render.Prim`
list, room and camera calibration): every pixel of the pinhole image gets its own ray
``o + t d`` with ``d = forward + xn * right - yn * up`` (so ``t`` is the z-depth), and that ray is
intersected with the floor and ceiling planes, the four walls and every box, cylinder and
sphere. There is no culling, no per-column sharing and no bounding test: each primitive costs a
full pass of numpy arithmetic over all pixels. The nearest hit per pixel gives the depth and the
object id.

Two surface models:

* ``caps=True`` (default): solids as they are in 3-D. Boxes are oriented slabs in x, y and z,
  cylinders have their top and bottom discs, so a camera above an obstacle sees its top.
* ``caps=False``: the fast renderer's surface model. Vertical primitives are drawn by their
  side walls only (the first crossing of the footprint outline, if it lies within [z0, z1]);
  spheres are the same in both models. This isolates numerical agreement from the 2.5-D
  approximation.

Object ids follow the fast renderer: FLOOR, CEILING, WALL0 + {0: x = 0, 1: x = sx, 2: y = 0,
3: y = sy}, then ``Prim.obj``. Ties keep the earlier candidate (floor, ceiling, walls, prims in
list order), as the fast renderer's strict depth test does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from perception.frames import CameraInfo
from sim_fixtures.render import CEILING, FLOOR, WALL0, Prim

EPS = 1e-6


@dataclass
class NaiveFrame:
    t: np.ndarray  # (H, W) float64: ray parameter of the nearest hit = z-depth along the optical axis
    R: np.ndarray  # (H, W) float64: horizontal range to the hit (the fast renderer's ``Buffers.R``)
    OBJ: np.ndarray  # (H, W) int16: object id of the nearest hit, -1 for none


def camera_position(info: CameraInfo, body_pose: tuple[float, float, float]) -> tuple[float, float, float]:
    """World position of the optical centre for a robot at ``body_pose`` (as ``SimCamera.render`` places it)."""
    x, y, th = body_pose
    c, s = math.cos(th), math.sin(th)
    mx, my, mz = info.mount_m
    return x + c * mx - s * my, y + s * mx + c * my, mz


def pixel_rays(info: CameraInfo, heading: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """World direction (dx, dy, dz) of the ray through every pixel centre of a level pinhole camera.

    ``heading`` is the optical axis azimuth in the world (body theta + mount yaw). The vectors are
    not normalised: their component along the optical axis is 1, so the ray parameter is z-depth.
    """
    xn = (np.arange(info.width, dtype=np.float64) - info.cx) / info.fx
    yn = (np.arange(info.height, dtype=np.float64) - info.cy) / info.fy
    XN, YN = np.meshgrid(xn, yn)  # (H, W) each: one independent ray per pixel
    fx_, fy_ = math.cos(heading), math.sin(heading)  # forward
    rx, ry = math.sin(heading), -math.cos(heading)  # right (image +x)
    return fx_ + XN * rx, fy_ + XN * ry, -YN


class _Nearest:
    """Running nearest hit over all candidates."""

    def __init__(self, shape: tuple[int, int]) -> None:
        self.t = np.full(shape, np.inf)
        self.obj = np.full(shape, -1, np.int16)

    def offer(self, hit: np.ndarray, t: np.ndarray, obj: int) -> None:
        closer = hit & (t < self.t)
        np.copyto(self.t, t, where=closer)
        self.obj[closer] = obj


def _plane(o: float, d: np.ndarray, level: float) -> np.ndarray:
    """Ray parameter where the coordinate ``o + t d`` reaches ``level`` (inf where parallel)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return (level - o) / d


def _in(v: np.ndarray, lo: float, hi: float) -> np.ndarray:
    return (v >= lo - 1e-9) & (v <= hi + 1e-9)


def _room(near: _Nearest, p, d, room, ceiling_z) -> None:
    px, py, pz = p
    dx, dy, dz = d
    sx, sy = room
    # floor z = 0 and ceiling z = ceiling_z, bounded by the room
    for level, obj in ((0.0, FLOOR), (ceiling_z, CEILING)):
        t = _plane(pz, dz, level)
        hit = (t > EPS) & _in(px + t * dx, 0.0, sx) & _in(py + t * dy, 0.0, sy)
        near.offer(hit, t, obj)
    # walls x = 0, x = sx (bounded in y, z) and y = 0, y = sy (bounded in x, z)
    for level, obj in ((0.0, WALL0), (sx, WALL0 + 1)):
        t = _plane(px, dx, level)
        hit = (t > EPS) & _in(py + t * dy, 0.0, sy) & _in(pz + t * dz, 0.0, ceiling_z)
        near.offer(hit, t, obj)
    for level, obj in ((0.0, WALL0 + 2), (sy, WALL0 + 3)):
        t = _plane(py, dy, level)
        hit = (t > EPS) & _in(px + t * dx, 0.0, sx) & _in(pz + t * dz, 0.0, ceiling_z)
        near.offer(hit, t, obj)


def _slab(o: float, d: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d
        t1, t2 = (lo - o) * inv, (hi - o) * inv
    return np.fmin(t1, t2), np.fmax(t1, t2)  # fmin/fmax: a NaN (0 * inf) does not poison the interval


def _box(near: _Nearest, pr: Prim, p, d, caps: bool) -> None:
    px, py, pz = p
    dx, dy, dz = d
    c, s = math.cos(pr.yaw), math.sin(pr.yaw)
    ox, oy = px - pr.x, py - pr.y
    lx, ly = c * ox + s * oy, -s * ox + c * oy
    ldx, ldy = c * dx + s * dy, -s * dx + c * dy
    txn, txf = _slab(lx, ldx, -pr.a, pr.a)
    tyn, tyf = _slab(ly, ldy, -pr.b, pr.b)
    tn, tf = np.maximum(txn, tyn), np.minimum(txf, tyf)
    if caps:
        tzn, tzf = _slab(pz, dz, pr.z0, pr.z1)
        tn, tf = np.maximum(tn, tzn), np.minimum(tf, tzf)
        hit = (tf >= tn) & (tn > EPS)
    else:
        hit = (tf >= tn) & (tn > EPS) & _in(pz + tn * dz, pr.z0, pr.z1)
    near.offer(hit, tn, pr.obj)


def _cylinder(near: _Nearest, pr: Prim, p, d, caps: bool) -> None:
    px, py, pz = p
    dx, dy, dz = d
    ox, oy = px - pr.x, py - pr.y
    a = dx * dx + dy * dy
    b = ox * dx + oy * dy
    disc = b * b - a * (ox * ox + oy * oy - pr.a * pr.a)
    t = (-b - np.sqrt(np.maximum(disc, 0.0))) / a
    hit = (disc >= 0) & (t > EPS) & _in(pz + t * dz, pr.z0, pr.z1)
    near.offer(hit, t, pr.obj)
    if caps:
        r2 = pr.a * pr.a
        for level in (pr.z0, pr.z1):
            tc = _plane(pz, dz, level)
            hx, hy = ox + tc * dx, oy + tc * dy
            near.offer((tc > EPS) & (hx * hx + hy * hy <= r2), tc, pr.obj)


def _sphere(near: _Nearest, pr: Prim, p, d) -> None:
    px, py, pz = p
    dx, dy, dz = d
    ox, oy, oz = px - pr.x, py - pr.y, pz - 0.5 * (pr.z0 + pr.z1)
    a = dx * dx + dy * dy + dz * dz
    b = ox * dx + oy * dy + oz * dz
    disc = b * b - a * (ox * ox + oy * oy + oz * oz - pr.a * pr.a)
    t = (-b - np.sqrt(np.maximum(disc, 0.0))) / a
    near.offer((disc >= 0) & (t > EPS), t, pr.obj)


def naive_render(info: CameraInfo, prims: list[Prim], body_pose: tuple[float, float, float],
                 room: tuple[float, float], ceiling_z: float, caps: bool = True) -> NaiveFrame:
    """Ray-cast every pixel of the pinhole camera ``info`` on a robot at ``body_pose`` against every primitive."""
    if info.model != "pinhole":
        raise ValueError(f"the naive renderer handles pinhole cameras only, not {info.model!r}")
    p = camera_position(info, body_pose)
    d = pixel_rays(info, body_pose[2] + info.yaw_rad)
    near = _Nearest((info.height, info.width))
    _room(near, p, d, room, ceiling_z)
    for pr in prims:
        if pr.kind == "box":
            _box(near, pr, p, d, caps)
        elif pr.kind == "cyl":
            _cylinder(near, pr, p, d, caps)
        elif pr.kind == "sphere":
            _sphere(near, pr, p, d)
        else:
            raise ValueError(f"unknown primitive kind {pr.kind!r}")
    hnorm = np.hypot(d[0], d[1])
    return NaiveFrame(near.t, near.t * hnorm, near.obj)


def naive_render_camera(cam, prims: list[Prim], body_pose: tuple[float, float, float], caps: bool = True
                        ) -> NaiveFrame:
    """Same, taking the room and ceiling from a ``SimCamera``'s fast renderer so both see the same scene."""
    r = cam.renderer
    if abs(r.cam_z - cam.info.mount_m[2]) > 1e-9:
        raise ValueError("camera height differs between CameraInfo and its renderer")
    return naive_render(cam.info, prims, body_pose, tuple(r.room), float(r.ceiling_z), caps)
