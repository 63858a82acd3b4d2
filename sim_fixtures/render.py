"""A 2.5-D renderer for level cameras in a room of vertical primitives.

Every scene part is a vertical extrusion (boxes, cylinders: walls, obstacles, legs, bodies) or a
sphere (heads), and every camera is level (no roll or pitch). A column of a pinhole image then
shares one azimuth, so each primitive is hit at one horizontal range per column and covers one
contiguous run of rows. The renderer intersects each primitive with the columns only (a few
hundred 2-D rays), culls to the rows and columns it covers, and depth-tests inside that block.
The omnidirectional camera renders the same way into a polar panorama (columns = azimuth,
rows = ring radius) that ``cv2.remap`` turns into the ring image. Floor and ceiling depend on
the camera height only, so they are computed once per camera and reused every tick.

Buffers hold per cell: horizontal range ``R`` to the surface, object id ``OBJ``, a texture
coordinate along the surface ``S`` and a shading factor ``SH``; shading into RGB or thermal
grey levels, depth and ground-truth boxes are derived from them afterwards.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

FLOOR, CEILING, WALL0 = 0, 1, 2  # walls x=0, x=sx, y=0, y=sy are WALL0 .. WALL0 + 3
FIRST_FREE_ID = WALL0 + 4
AMBIENT, DIFFUSE = 0.42, 0.68


@dataclass(frozen=True)
class Prim:
    """One scene part in world coordinates. Spheres use (z0 + z1) / 2 as centre and ``a`` as radius."""

    kind: str  # "box" | "cyl" | "sphere"
    x: float
    y: float
    z0: float
    z1: float
    a: float  # box half-size along its x / radius
    b: float = 0.0  # box half-size along its y
    yaw: float = 0.0
    obj: int = FIRST_FREE_ID
    actor: int = -1  # index of the actor it belongs to (ground-truth boxes), -1 for none


@dataclass
class Light:
    azimuth: float
    elevation: float

    @property
    def horizontal(self) -> tuple[float, float]:
        c = np.cos(self.elevation)
        return c * np.cos(self.azimuth), c * np.sin(self.azimuth)


class RayGrid:
    """Rays of a level camera grouped in columns of one body-frame azimuth each."""

    az_body: np.ndarray  # (W,)
    tan_e: np.ndarray  # (H, W) or (H, 1): tangent of each cell's elevation above the horizon
    H: int
    W: int
    periodic: bool = False  # columns wrap around (a 360-degree panorama)

    def row_span(self, c0: int, c1: int, tan_lo: np.ndarray, tan_hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per column in [c0, c1): first row and one past the last row whose elevation lies in [lo, hi]."""
        raise NotImplementedError


class PinholeGrid(RayGrid):
    def __init__(self, width: int, height: int, fx: float, fy: float, cx: float, cy: float, yaw: float) -> None:
        self.W, self.H = width, height
        self.fy, self.cy = fy, cy
        xn = (np.arange(width) - cx) / fx
        self.hnorm = np.sqrt(xn * xn + 1.0)  # horizontal length of the ray (xn, ., 1)
        self.az_body = yaw - np.arctan(xn)
        yn = (np.arange(height) - cy) / fy
        self.tan_e = (-yn[:, None] / self.hnorm[None, :]).astype(np.float32)
        self.depth_factor = (1.0 / self.hnorm).astype(np.float32)  # z-depth = horizontal range * this

    def row_span(self, c0, c1, tan_lo, tan_hi):
        s = self.fy * self.hnorm[c0:c1]
        start = np.ceil(self.cy - tan_hi * s - 1e-9)
        end = np.floor(self.cy - tan_lo * s + 1e-9) + 1
        return np.clip(start, 0, self.H).astype(np.int64), np.clip(end, 0, self.H).astype(np.int64)


class PanoramaGrid(RayGrid):
    """Polar panorama of an omnidirectional camera: column = azimuth, row = elevation (increasing)."""

    periodic = True

    def __init__(self, width: int, elevations: np.ndarray, yaw: float) -> None:
        self.W, self.H = width, len(elevations)
        self.phi = 2 * np.pi * (np.arange(width) + 0.5) / width  # angle in the ring image
        self.az_body = yaw - self.phi  # image +x is the yaw direction; image +y is to the robot's right
        self.tan_1d = np.tan(elevations)
        self.tan_e = self.tan_1d.astype(np.float32)[:, None]

    def row_span(self, c0, c1, tan_lo, tan_hi):
        start = np.searchsorted(self.tan_1d, tan_lo, side="left")
        end = np.searchsorted(self.tan_1d, tan_hi, side="right")
        return start.astype(np.int64), end.astype(np.int64)


@dataclass
class Buffers:
    R: np.ndarray
    OBJ: np.ndarray
    S: np.ndarray
    SH: np.ndarray
    cos_a: np.ndarray
    sin_a: np.ndarray
    cam: tuple[float, float, float]
    silhouettes: dict[int, np.ndarray] = field(default_factory=dict)  # actor -> bool mask ignoring occluders
    actor_blocks: dict[int, list[int]] = field(default_factory=dict)  # actor -> [r0, r1, c0, c1] bounding block


def _runs(idx: np.ndarray) -> list[tuple[int, int]]:
    """Contiguous runs [start, end) of sorted column indices."""
    if idx.size == 0:
        return []
    breaks = np.nonzero(np.diff(idx) > 1)[0]
    starts = np.concatenate([[idx[0]], idx[breaks + 1]])
    ends = np.concatenate([idx[breaks] + 1, [idx[-1] + 1]])
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


class GridRenderer:
    """Renders the scene into one RayGrid for a camera at a given height."""

    def __init__(self, grid: RayGrid, cam_z: float, room: tuple[float, float], ceiling_z: float, light: Light):
        self.grid, self.cam_z, self.room, self.ceiling_z, self.light = grid, cam_z, room, ceiling_z, light
        tan = np.broadcast_to(grid.tan_e, (grid.H, grid.W))
        with np.errstate(divide="ignore"):
            floor_r = np.where(tan < 0, cam_z / np.maximum(-tan, 1e-12), np.inf)
            ceil_r = np.where(tan > 0, (ceiling_z - cam_z) / np.maximum(tan, 1e-12), np.inf)
        self.R0 = np.minimum(floor_r, ceil_r).astype(np.float32)
        self.OBJ0 = np.where(tan < 0, FLOOR, CEILING).astype(np.int16)
        floor_shade = AMBIENT + DIFFUSE * np.sin(light.elevation)
        self.SH0 = np.where(tan < 0, floor_shade, 0.75).astype(np.float32)
        self.S0 = np.zeros((grid.H, grid.W), np.float32)

    # -- column intersections -------------------------------------------------------------------------------
    def _hit_walls(self, px, py, ca, sa):
        sx, sy = self.room
        with np.errstate(divide="ignore", invalid="ignore"):
            tx = np.where(ca > 0, (sx - px) / ca, np.where(ca < 0, -px / ca, np.inf))
            ty = np.where(sa > 0, (sy - py) / sa, np.where(sa < 0, -py / sa, np.inf))
        xwall = tx < ty
        r = np.where(xwall, tx, ty)
        obj = np.where(xwall, np.where(ca > 0, WALL0 + 1, WALL0), np.where(sa > 0, WALL0 + 3, WALL0 + 2))
        s = np.where(xwall, py + r * sa, px + r * ca)
        nx = np.where(xwall, -np.sign(ca), 0.0)
        ny = np.where(xwall, 0.0, -np.sign(sa))
        return r, obj.astype(np.int16), s, self._shade(nx, ny)

    def _shade(self, nx, ny):
        lx, ly = self.light.horizontal
        return (AMBIENT + DIFFUSE * np.maximum(0.0, nx * lx + ny * ly)).astype(np.float32)

    def _hit_box(self, p: Prim, px, py, ca, sa):
        c, s = np.cos(p.yaw), np.sin(p.yaw)
        ox, oy = px - p.x, py - p.y
        lx, ly = c * ox + s * oy, -s * ox + c * oy
        dx, dy = c * ca + s * sa, -s * ca + c * sa
        with np.errstate(divide="ignore", invalid="ignore"):
            ix, iy = 1.0 / dx, 1.0 / dy
            t1, t2 = (-p.a - lx) * ix, (p.a - lx) * ix
            t3, t4 = (-p.b - ly) * iy, (p.b - ly) * iy
            txn, tyn = np.minimum(t1, t2), np.minimum(t3, t4)
            tn = np.maximum(txn, tyn)
            tf = np.minimum(np.maximum(t1, t2), np.maximum(t3, t4))
            hit = (tf >= tn) & (tn > 1e-6)
        xface = txn > tyn
        nlx = np.where(xface, -np.sign(dx), 0.0)
        nly = np.where(xface, 0.0, -np.sign(dy))
        hx, hy = lx + tn * dx, ly + tn * dy
        tex_s = np.where(xface, hy + p.b * (1 + 2 * (nlx > 0)), hx + p.a * (2 + 2 * (nly > 0)) + 4 * p.b)
        return hit, tn, tf, tex_s, self._shade(c * nlx - s * nly, s * nlx + c * nly)

    def _hit_circle(self, p: Prim, px, py, ca, sa):
        ox, oy = px - p.x, py - p.y
        b = ox * ca + oy * sa
        disc = b * b - (ox * ox + oy * oy - p.a * p.a)
        hit = disc >= 0
        root = np.sqrt(np.maximum(disc, 0.0))
        t = -b - root
        hit &= t > 1e-6
        nx, ny = (ox + t * ca) / p.a, (oy + t * sa) / p.a
        return hit, t, -b + root, np.arctan2(ny, nx) * p.a, self._shade(nx, ny)

    # -- the frame --------------------------------------------------------------------------------------------
    def render(self, prims: list[Prim], cam_x: float, cam_y: float, yaw: float) -> Buffers:
        g = self.grid
        az = g.az_body + yaw
        ca, sa = np.cos(az), np.sin(az)
        buf = Buffers(self.R0.copy(), self.OBJ0.copy(), self.S0.copy(), self.SH0.copy(), ca, sa,
                      (cam_x, cam_y, self.cam_z))
        r, obj, s, sh = self._hit_walls(cam_x, cam_y, ca, sa)
        self._fill(buf, None, 0, g.W, r, np.full(g.W, 0.0), np.full(g.W, self.ceiling_z), obj, s, sh)
        for p in prims:
            if p.kind == "sphere":
                self._sphere(buf, p, cam_x, cam_y, ca, sa)
                continue
            hit, t, t_far, tex_s, shade = (self._hit_box if p.kind == "box" else self._hit_circle)(
                p, cam_x, cam_y, ca, sa)
            cols = np.flatnonzero(hit)
            cap_z = p.z1 if p.z1 < self.cam_z else (p.z0 if p.z0 > self.cam_z else None)
            for c0, c1 in _runs(cols):
                self._fill(buf, p, c0, c1, t[c0:c1], p.z0, p.z1, p.obj, tex_s[c0:c1], shade[c0:c1])
                if cap_z is not None:
                    self._cap(buf, p, c0, c1, t[c0:c1], t_far[c0:c1], cap_z)
        return buf

    def _cap(self, buf: Buffers, p: Prim, c0: int, c1: int, t_near, t_far, z: float) -> None:
        """The top (or bottom) face of a box or cylinder: inside the footprint the ray runs from t_near to
        t_far, so the face covers the rows whose elevation meets height z between those ranges."""
        dz = z - self.cam_z
        a, b = dz / t_near, dz / np.maximum(t_far, t_near + 1e-9)
        rs, re = self.grid.row_span(c0, c1, np.minimum(a, b), np.maximum(a, b))
        if not np.any(re > rs):
            return
        r0, r1 = int(rs.min()), int(re.max())
        rows = np.arange(r0, r1)[:, None]
        cover = (rows >= rs[None, :]) & (rows < re[None, :])
        tan = np.broadcast_to(self.grid.tan_e, (self.grid.H, self.grid.W))[r0:r1, c0:c1]
        with np.errstate(divide="ignore"):
            rng = (np.float32(dz) / tan).astype(np.float32)
        Rb = buf.R[r0:r1, c0:c1]
        vis = cover & (rng < Rb) & (rng > 0)
        up = dz < 0
        shade = AMBIENT + DIFFUSE * np.sin(self.light.elevation) if up else AMBIENT
        np.copyto(Rb, rng, where=vis)
        np.copyto(buf.OBJ[r0:r1, c0:c1], np.int16(p.obj), where=vis)
        np.copyto(buf.S[r0:r1, c0:c1], rng, where=vis)
        np.copyto(buf.SH[r0:r1, c0:c1], np.float32(shade), where=vis)
        if p.actor >= 0:
            self._silhouette(buf, p.actor, r0, r1, c0, c1, cover)

    def _fill(self, buf: Buffers, p: Prim | None, c0, c1, r, z0, z1, obj, s, sh) -> None:
        zc = self.cam_z
        rs, re = self.grid.row_span(c0, c1, (np.asarray(z0) - zc) / r, (np.asarray(z1) - zc) / r)
        if not np.any(re > rs):
            return
        r0, r1 = int(rs.min()), int(re.max())
        rows = np.arange(r0, r1)[:, None]
        cover = (rows >= rs[None, :]) & (rows < re[None, :])
        Rb = buf.R[r0:r1, c0:c1]
        r32 = r.astype(np.float32)[None, :]
        vis = cover & (r32 < Rb)
        np.copyto(Rb, r32, where=vis)
        np.copyto(buf.OBJ[r0:r1, c0:c1], np.asarray(obj, dtype=np.int16)[None, ...] if np.ndim(obj) else
                  np.int16(obj), where=vis)
        np.copyto(buf.S[r0:r1, c0:c1], np.asarray(s, dtype=np.float32)[None, :], where=vis)
        np.copyto(buf.SH[r0:r1, c0:c1], np.asarray(sh, dtype=np.float32)[None, :], where=vis)
        if p is not None and p.actor >= 0:
            self._silhouette(buf, p.actor, r0, r1, c0, c1, cover)

    def _silhouette(self, buf: Buffers, actor: int, r0, r1, c0, c1, cover) -> None:
        sil = buf.silhouettes.get(actor)
        if sil is None:
            sil = buf.silhouettes[actor] = np.zeros((self.grid.H, self.grid.W), bool)
            buf.actor_blocks[actor] = [r0, r1, c0, c1]
        sil[r0:r1, c0:c1] |= cover
        b = buf.actor_blocks[actor]
        b[0], b[1], b[2], b[3] = min(b[0], r0), max(b[1], r1), min(b[2], c0), max(b[3], c1)

    def _sphere(self, buf: Buffers, p: Prim, px, py, ca, sa) -> None:
        zc = 0.5 * (p.z0 + p.z1)
        hit, t_near, _, _, _ = self._hit_circle(p, px, py, ca, sa)
        cols = np.flatnonzero(hit)
        if cols.size == 0:
            return
        dist = np.hypot(p.x - px, p.y - py)
        t_far = dist + p.a
        for c0, c1 in _runs(cols):
            tn = np.maximum(t_near[c0:c1], 1e-3)
            lo = np.minimum((p.z0 - self.cam_z) / tn, (p.z0 - self.cam_z) / t_far)
            hi = np.maximum((p.z1 - self.cam_z) / tn, (p.z1 - self.cam_z) / t_far)
            rs, re = self.grid.row_span(c0, c1, lo, hi)
            if not np.any(re > rs):
                continue
            r0, r1 = int(rs.min()), int(re.max())
            tan = np.broadcast_to(self.grid.tan_e, (self.grid.H, self.grid.W))[r0:r1, c0:c1]
            dx, dy = ca[None, c0:c1], sa[None, c0:c1]
            ox, oy, oz = px - p.x, py - p.y, self.cam_z - zc
            a = 1.0 + tan * tan
            b = 2.0 * (ox * dx + oy * dy + oz * tan)
            cq = ox * ox + oy * oy + oz * oz - p.a * p.a
            disc = b * b - 4 * a * cq
            cover = disc >= 0
            t = (-b - np.sqrt(np.maximum(disc, 0.0))) / (2 * a)
            cover &= t > 1e-6
            Rb = buf.R[r0:r1, c0:c1]
            t32 = t.astype(np.float32)
            vis = cover & (t32 < Rb)
            nx, ny, nz = (ox + t * dx) / p.a, (oy + t * dy) / p.a, (oz + t * tan) / p.a
            lx, ly = self.light.horizontal
            shade = AMBIENT + DIFFUSE * np.maximum(0.0, nx * lx + ny * ly + nz * np.sin(self.light.elevation))
            np.copyto(Rb, t32, where=vis)
            np.copyto(buf.OBJ[r0:r1, c0:c1], np.int16(p.obj), where=vis)
            np.copyto(buf.S[r0:r1, c0:c1], (np.arctan2(ny, nx) * p.a).astype(np.float32), where=vis)
            np.copyto(buf.SH[r0:r1, c0:c1], shade.astype(np.float32), where=vis)
            if p.actor >= 0:
                self._silhouette(buf, p.actor, r0, r1, c0, c1, cover)


def texel_index(buf: Buffers, grid: RayGrid, mat_of_obj: np.ndarray, tex: int, texels_per_m: float) -> np.ndarray:
    """Flat index into a (materials, tex, tex) atlas for every cell: floor and ceiling use world x, y;
    vertical surfaces use the coordinate along the surface and the height. ``tex`` is a power of two."""
    px, py, pz = buf.cam
    vertical = buf.OBJ > CEILING
    u = buf.R * buf.cos_a.astype(np.float32)[None, :]
    u += np.float32(px)
    np.copyto(u, buf.S, where=vertical)
    v = buf.R * buf.sin_a.astype(np.float32)[None, :]
    v += np.float32(py)
    np.copyto(v, buf.R * grid.tan_e + np.float32(pz), where=vertical)
    u *= np.float32(texels_per_m)
    v *= np.float32(texels_per_m)
    shift = int(tex).bit_length() - 1
    iu = u.astype(np.int32)
    iu &= tex - 1
    iv = v.astype(np.int32)
    iv &= tex - 1
    idx = mat_of_obj[buf.OBJ].astype(np.int32)
    idx <<= 2 * shift
    iv <<= shift
    idx |= iv
    idx |= iu
    return idx
