"""Simulated cameras: stereo RGB with depth, thermal stereo, omnidirectional thermal ring, a single thermal camera.

Each camera owns a :class:`~sim_fixtures.render.GridRenderer` and turns its buffers into what a
real sensor delivers: a BGR or grey image with exposure changes, vignetting, noise and motion
blur; a depth map in metres whose noise grows with range as stereo's does (sigma_z = z^2 sigma_d /
(f B)), NaN beyond range and at depth edges where stereo matching fails; and ground-truth boxes
of every person and robot in view, measured on the rendered pixels.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from perception.cameras import OmniCamera, PinholeCamera
from perception.frames import BoxTruth, CameraInfo, quantise_depth_m
from sim_fixtures.render import Buffers, GridRenderer, Light, PanoramaGrid, PinholeGrid, Prim, texel_index
from sim_fixtures.scenario import CameraSpec
from sim_fixtures.textures import TEX, TEXELS_PER_M

NOISE_BANK = 6  # noise frames drawn once per camera and picked per tick: cheap, still seeded
THERMAL_RANGE_C = (14.0, 44.0)  # fixed radiometric mapping to grey levels 0..255
EXPOSURE_S = 0.012  # for motion blur
LIGHT_STEPS = 64  # shading factor quantised to 1/64 so cv2 can apply it to uint8 colours in one pass


@dataclass
class SceneTables:
    """Per-object lookup tables the cameras shade with (indexed by object id)."""

    mat_of_obj: np.ndarray  # int16, object id -> atlas row
    temp_of_obj: np.ndarray  # float32 degC, each object's base temperature
    atlas: np.ndarray  # (materials * TEX * TEX,) uint32: BGRA texels packed, so one gather fetches a colour
    thermal_atlas: np.ndarray  # (materials * TEX * TEX,) uint8 grey levels: temperature plus texture detail
    actor_ranges: list[tuple[str, str, int, int]]  # (actor name, kind, first id, one past last id)
    # thermal atlases of cameras whose radiometric range is not THERMAL_RANGE_C, keyed by (coldest, hottest) degC
    thermal_by_range: dict[tuple[float, float], np.ndarray] = field(default_factory=dict)


class SimCamera:
    """One simulated camera mounted on a robot."""

    def __init__(self, info: CameraInfo, spec: CameraSpec, renderer: GridRenderer, rng: np.random.Generator,
                 baseline_m: float = 0.0, supersample: int = 1) -> None:
        self.info, self.spec, self.renderer, self.baseline = info, spec, renderer, baseline_m
        self.supersample = int(supersample)  # grid columns per image (or panorama) column
        g = renderer.grid
        h, w = g.H, g.W // self.supersample
        channels = 3 if info.modality == "rgb" else 1
        shape = (NOISE_BANK, h, w, 3) if channels == 3 else (NOISE_BANK, h, w)
        # int16, added with saturation by cv2.add
        self.noise = np.rint(rng.standard_normal(shape, dtype=np.float32) * spec.noise_std).astype(np.int16)
        self.depth_noise = rng.standard_normal((NOISE_BANK, h, w), dtype=np.float32) if info.has_depth else None
        self.dropout = (rng.random((NOISE_BANK, h, w)) < 0.003) if info.has_depth else None
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        rr = ((xx - w / 2) ** 2 + (yy - h / 2) ** 2) / ((w / 2) ** 2 + (h / 2) ** 2)
        self.vignette = (1.0 - 0.25 * rr).astype(np.float32)
        self.exposure_bias = float(rng.uniform(0.92, 1.08))

    def render(self, prims: list[Prim], body_pose, tables: SceneTables, gain: float, yaw_rate: float, pick: int
               ) -> tuple[np.ndarray, np.ndarray | None, list[BoxTruth]]:
        x, y, th = body_pose
        c, s = math.cos(th), math.sin(th)
        mx, my, _ = self.info.mount_m
        cam_x, cam_y = x + c * mx - s * my, y + s * mx + c * my
        buf = self.renderer.render(prims, cam_x, cam_y, th)
        if self.info.modality == "rgb":
            img = self._shade_rgb(buf, tables, gain * self.exposure_bias, pick)
        else:
            img = self._shade_thermal(buf, tables, pick)
        if self.spec.motion_blur:
            k = int(abs(yaw_rate) * EXPOSURE_S * self.info.fx)
            if k >= 2:
                img = cv2.blur(img, (k, 1))
        depth = self._depth(buf, pick) if self.info.has_depth else None
        k = self.supersample
        if k == 1:
            boxes = self._boxes(buf.OBJ, buf.silhouettes, buf.actor_blocks, tables)
        else:  # ids and silhouettes: each column's middle sample
            blocks = {a: [r0, r1, c0 // k, -(-c1 // k)] for a, (r0, r1, c0, c1) in buf.actor_blocks.items()}
            boxes = self._boxes(buf.OBJ[:, k // 2::k], {a: m[:, k // 2::k] for a, m in buf.silhouettes.items()},
                                blocks, tables)
        return img, depth, boxes

    def _shade_rgb(self, buf: Buffers, tables: SceneTables, gain: float, pick: int) -> np.ndarray:
        idx = texel_index(buf, self.renderer.grid, tables.mat_of_obj, TEX, TEXELS_PER_M)
        h, w = idx.shape
        bgra = np.take(tables.atlas, idx).view(np.uint8).reshape(h, w, 4)
        light = buf.SH * (self.vignette * np.float32(gain * LIGHT_STEPS))
        light8 = cv2.convertScaleAbs(light)
        lit = cv2.multiply(bgra, cv2.merge([light8, light8, light8, light8]), scale=1.0 / LIGHT_STEPS)
        return cv2.add(cv2.cvtColor(lit, cv2.COLOR_BGRA2BGR), self.noise[pick], dtype=cv2.CV_8U)

    def _thermal_grey(self, buf: Buffers, tables: SceneTables) -> np.ndarray:
        idx = texel_index(buf, self.renderer.grid, tables.mat_of_obj, TEX, TEXELS_PER_M)
        rng = self.info.temp_range_c
        atlas = tables.thermal_atlas if rng is None else tables.thermal_by_range.get(tuple(rng), tables.thermal_atlas)
        return np.take(atlas, idx)

    def _shade_thermal(self, buf: Buffers, tables: SceneTables, pick: int) -> np.ndarray:
        grey = _column_means(self._thermal_grey(buf, tables), self.supersample)
        grey = cv2.GaussianBlur(grey, (5, 5), 1.1)
        return cv2.add(grey, self.noise[pick], dtype=cv2.CV_8U)

    def _depth(self, buf: Buffers, pick: int) -> np.ndarray:
        grid = self.renderer.grid
        assert isinstance(grid, PinholeGrid)
        z = buf.R * grid.depth_factor[None, :]
        sigma = z * z * (self.spec.disparity_noise_px / (self.info.fx * self.baseline))
        noisy = z + sigma * self.depth_noise[pick]
        edge = np.zeros(z.shape, np.uint8)
        jump = np.abs(np.diff(z, axis=1)) > 0.04 * z[:, 1:]
        edge[:, 1:][jump] = 1
        edge = cv2.dilate(edge, np.ones((1, 5), np.uint8))
        invalid = ((z < self.spec.min_range_m) | (z > self.spec.max_range_m) | (noisy > self.spec.max_range_m)
                   | (edge > 0) | self.dropout[pick])
        noisy[invalid] = np.nan
        return quantise_depth_m(noisy)

    def _boxes(self, obj: np.ndarray, silhouettes: dict[int, np.ndarray], blocks: dict[int, list[int]],
               tables: SceneTables) -> list[BoxTruth]:
        out = []
        h, w = obj.shape
        for actor, sil in silhouettes.items():
            name, kind, lo, hi = tables.actor_ranges[actor]
            r0, r1, c0, c1 = blocks[actor]
            out.append(_box_truth(name, kind, obj[r0:r1, c0:c1], sil[r0:r1, c0:c1], lo, hi, (c0, r0), (w, h)))
        return out


def _box_truth(name, kind, obj, sil, lo, hi, offset, size) -> BoxTruth:
    full_n = int(np.count_nonzero(sil))
    vis = (obj >= lo) & (obj < hi)
    vis_n = int(np.count_nonzero(vis))
    ox, oy = offset

    def bbox(mask) -> tuple[float, float, float, float] | None:
        x, y, bw, bh = cv2.boundingRect(mask.astype(np.uint8))
        return None if bw == 0 else (float(x + ox), float(y + oy), float(bw), float(bh))

    full = bbox(sil) if full_n else None
    truncated = full is not None and (full[0] <= 0 or full[1] <= 0 or full[0] + full[2] >= size[0]
                                      or full[1] + full[3] >= size[1])
    return BoxTruth(name, kind, bbox(vis) if vis_n else None, full, vis_n / full_n if full_n else 0.0, truncated)


class OmniSimCamera(SimCamera):
    """Renders a polar panorama and remaps it to the ring image of a central catadioptric camera."""

    def __init__(self, info: CameraInfo, spec: CameraSpec, renderer: GridRenderer, rng: np.random.Generator,
                 model: OmniCamera, r_in: float, r_out: float, supersample: int = 1) -> None:
        self.model, self.r_in, self.r_out = model, r_in, r_out
        super().__init__(info, spec, renderer, rng, supersample=supersample)
        h, w = info.height, info.width
        self.noise = np.rint(rng.standard_normal((NOISE_BANK, h, w), dtype=np.float32) * spec.noise_std
                             ).astype(np.int16)
        g = renderer.grid
        yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
        dx, dy = xx - model.cx, yy - model.cy
        rho = np.hypot(dx, dy)
        phi = np.mod(np.arctan2(dy, dx), 2 * np.pi)
        n_cols = g.W // self.supersample
        self.map_x = (phi / (2 * np.pi) * n_cols - 0.5 + 1.0).astype(np.float32)  # +1: one wrap column padded in front
        self.map_y = ((rho - r_in) / (r_out - r_in) * g.H - 0.5).astype(np.float32)
        self.inside = (rho >= r_in) & (rho <= r_out)
        self.map_y[~self.inside] = -10.0  # lands on the constant (black) border

    def _to_ring(self, pano: np.ndarray, interp: int) -> np.ndarray:
        padded = np.concatenate([pano[:, -1:], pano, pano[:, :1]], axis=1)
        return cv2.remap(padded, self.map_x, self.map_y, interp, borderMode=cv2.BORDER_CONSTANT, borderValue=0)

    def render(self, prims, body_pose, tables, gain, yaw_rate, pick):
        x, y, th = body_pose
        c, s = math.cos(th), math.sin(th)
        mx, my, _ = self.info.mount_m
        buf = self.renderer.render(prims, x + c * mx - s * my, y + s * mx + c * my, th)
        pano = _column_means(self._thermal_grey(buf, tables), self.supersample)
        k = self.supersample  # ids and silhouettes: each column's middle sample
        ring = cv2.GaussianBlur(self._to_ring(pano, cv2.INTER_LINEAR), (5, 5), 1.0)
        img = cv2.add(ring, self.noise[pick], dtype=cv2.CV_8U)
        img[~self.inside] = 0
        obj = self._to_ring(np.ascontiguousarray(buf.OBJ[:, k // 2::k]), cv2.INTER_NEAREST)
        obj[~self.inside] = -1
        boxes = []
        h, w = obj.shape
        for actor, sil in buf.silhouettes.items():
            name, kind, lo_id, hi_id = tables.actor_ranges[actor]
            ring_sil = self._to_ring(np.ascontiguousarray(sil[:, k // 2::k]).astype(np.uint8), cv2.INTER_NEAREST) > 0
            boxes.append(_box_truth(name, kind, obj, ring_sil, lo_id, hi_id, (0, 0), (w, h)))
        return img, None, boxes


def _column_means(grid_image: np.ndarray, k: int) -> np.ndarray:
    """Each run of ``k`` grid columns averaged into one image column: what a pixel that integrates light sees."""
    if k == 1:
        return grid_image
    return cv2.resize(grid_image, (grid_image.shape[1] // k, grid_image.shape[0]), interpolation=cv2.INTER_AREA)


def thermal_grey_levels(temps_c: np.ndarray, temp_range_c: tuple[float, float] = THERMAL_RANGE_C) -> np.ndarray:
    """The radiometric mapping of the simulated thermal cameras: degC to grey levels, linear, clipped to 0..255."""
    lo, hi = temp_range_c
    return np.clip((np.asarray(temps_c, dtype=np.float32) - lo) * (255.0 / (hi - lo)), 0, 255)


def _pinhole_grid(model: PinholeCamera, yaw: float, k: int) -> PinholeGrid:
    """The camera's ray grid with ``k`` samples across each pixel column, at the centres of its k equal parts."""
    return PinholeGrid(model.width * k, model.height, model.fx * k, model.fy, k * (model.cx + 0.5) - 0.5, model.cy,
                       yaw)


def make_cameras(kind: str, spec: CameraSpec, room, ceiling_z: float, light: Light, rng: np.random.Generator
                 ) -> list[SimCamera]:
    """The cameras one sensor kind contributes: stereo -> left/right (+depth), stereo_ir -> ir_left/ir_right,
    omni_ir -> omni, thermal -> thermal (a single perspective thermal camera), rgb -> rgb (one colour camera)."""
    yaw = math.radians(spec.yaw_deg)
    mx, my, mz = spec.mount_m
    k = int(spec.column_supersample)
    if k != 1 and kind in ("stereo", "rgb"):
        raise ValueError(f"column_supersample is for thermal and omni cameras; a {kind!r} camera renders one sample "
                         f"per column, got {k}")
    if kind in ("thermal", "rgb"):
        model = PinholeCamera.from_hfov(spec.width, spec.height, spec.hfov_deg)
        info = model.info(kind, (mx, my, mz), yaw, "thermal" if kind == "thermal" else "rgb")
        if kind == "thermal":
            info = dataclasses.replace(info, temp_range_c=tuple(float(v) for v in spec.temp_range_c))
        grid = _pinhole_grid(model, yaw, k)
        return [SimCamera(info, spec, GridRenderer(grid, mz, room, ceiling_z, light), rng, supersample=k)]
    if kind in ("stereo", "stereo_ir"):
        model = PinholeCamera.from_hfov(spec.width, spec.height, spec.hfov_deg)
        modality = "rgb" if kind == "stereo" else "thermal"
        names = ("left", "right") if kind == "stereo" else ("ir_left", "ir_right")
        right_dir = (math.sin(yaw), -math.cos(yaw))
        cams = []
        for i, name in enumerate(names):
            mount = (mx + i * spec.baseline_m * right_dir[0], my + i * spec.baseline_m * right_dir[1], mz)
            info = model.info(name, mount, yaw, modality, has_depth=(kind == "stereo" and i == 0))
            if modality == "thermal":
                info = dataclasses.replace(info, temp_range_c=tuple(float(v) for v in spec.temp_range_c))
            grid = _pinhole_grid(model, yaw, k)
            cams.append(SimCamera(info, spec, GridRenderer(grid, mz, room, ceiling_z, light), rng, spec.baseline_m,
                                  supersample=k))
        return cams
    if kind == "omni_ir":
        model = OmniCamera.ring(spec.width, spec.height, spec.xi, spec.elevation_deg)
        e_lo, e_hi = (math.radians(v) for v in spec.elevation_deg)
        r_in, r_out = float(model.radius_of_elevation(e_lo)), float(model.radius_of_elevation(e_hi))
        n_rows = int(math.ceil(r_out - r_in))
        radii = r_in + (np.arange(n_rows) + 0.5) * (r_out - r_in) / n_rows
        rays = model.lift(np.stack([model.cx + radii, np.full(n_rows, model.cy)], axis=1))
        elevations = np.arcsin(np.clip(-rays[:, 2], -1, 1))
        n_cols = 1024
        grid = PanoramaGrid(n_cols * k, elevations, yaw)
        info = dataclasses.replace(model.info("omni", (mx, my, mz), yaw),
                                   temp_range_c=tuple(float(v) for v in spec.temp_range_c))
        return [OmniSimCamera(info, spec, GridRenderer(grid, mz, room, ceiling_z, light), rng, model, r_in, r_out,
                              supersample=k)]
    raise ValueError(f"unknown sensor kind {kind!r}")
