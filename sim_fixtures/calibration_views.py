"""Calibration views in the simulator: a heated checkerboard seen by thermal cameras, and a 2-D laser scanning it.

The thesis heats its paper checkerboard with two 1000 W lamps: the dark squares absorb more and
become a few degrees warmer than the white ones, heat diffuses across the square edges, the
lamps heat the board unevenly and the board cools between views (Haider sec. 4.1.3, 4.3). Here
each view gets such a temperature map on the board plate (``board_temperature``), seen through a
camera's true lens model (``CameraTruth``: pinhole with Brown k1, k2, p1, p2, or Mei's
omnidirectional model) against a room at ambient temperature, with optics blur, thermal noise
and column fixed-pattern noise, mapped to grey levels like the simulator's thermal cameras.

Rendering is exact per pixel: every (sub-)pixel is lifted to its ray through the true model
(``cv2.undistortPoints`` iterated to convergence for the pinhole, the Mei lift for the omni
camera; the same models ``cv2.projectPoints`` / ``cv2.omnidir.projectPoints`` use), the ray is
cut with the board plane and the board's temperature map is sampled there; 2 x 2 supersampling
averages each pixel's area. So the true corner positions are exactly ``projectPoints`` of the
board's inner corners, which the tests check.

The laser is a Hokuyo-UTM-30LX-like 2-D scanner (270 degrees in 0.25 degree steps, 0.1 to 30 m,
1 cm range noise) in its own frame (x forward, y left, z up, scanning its z = 0 plane), placed
by a known camera-to-laser transform ``P_L = Phi P_C + Delta`` (thesis eq. 4.6); each beam is cut
with the board plate and otherwise with the walls of a room around the rig. (A full laser sensor
for the mission simulator lives elsewhere; this one only knows the board and the room.)

Everything is drawn from ``numpy.random.default_rng(seed)``: the same seed gives the same views.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import cv2
import numpy as np
from tqdm import tqdm

from perception.calibration.board import THESIS_BOARD, Board
from perception.calibration.camera_laser import ScanGeometry
from perception.calibration.view_files import ViewInput
from perception.cameras import OmniCamera, PinholeCamera
from sim_fixtures.scenario import OMNI_IR_DEFAULT, STEREO_IR_DEFAULT
from sim_fixtures.sensors import THERMAL_RANGE_C

TEXELS_PER_M = 1000.0  # board temperature map: one texel per millimetre
SUPERSAMPLE = 2  # per axis
UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-10)


# -------------------------------------------------------------------------------------------- camera truth
@dataclass(frozen=True, eq=False)
class CameraTruth:
    """A camera's true lens model: what the calibration should recover."""

    name: str
    model: str  # "pinhole" | "omni"
    width: int
    height: int
    K: np.ndarray  # (3, 3)
    dist: np.ndarray  # (4,) k1, k2, p1, p2
    xi: float = 0.0  # omni only
    ring_px: tuple[float, float] | None = None  # omni: inner and outer radius of the ring image

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """Camera-frame points (N, 3) to distorted pixels (N, 2) with OpenCV's own projection."""
        p = np.ascontiguousarray(np.atleast_2d(points_cam), dtype=np.float64).reshape(1, -1, 3)
        zero = np.zeros((3, 1))
        if self.model == "omni":
            uv, _ = cv2.omnidir.projectPoints(p, zero, zero, self.K, float(self.xi), self.dist.reshape(1, 4))
        else:
            uv, _ = cv2.projectPoints(p, zero, zero, self.K, self.dist)
        return uv.reshape(-1, 2)

    def lift(self, uv: np.ndarray) -> np.ndarray:
        """Distorted pixels (N, 2) to rays (N, 3) in the camera frame (not normalised)."""
        pts = np.ascontiguousarray(np.atleast_2d(uv), dtype=np.float64).reshape(-1, 1, 2)
        if self.model == "pinhole":
            xy = cv2.undistortPoints(pts, self.K, self.dist, criteria=UNDISTORT_CRITERIA).reshape(-1, 2)
            return np.concatenate([xy, np.ones((len(xy), 1))], axis=1)
        # Mei: pixel = K distort(m), m = (x, y) / (z + xi) on the unit sphere; undistort in m space, then lift
        m_d = cv2.undistortPoints(pts, self.K, np.zeros(4)).reshape(-1, 2)  # K^-1 only (skew 0)
        m = cv2.undistortPoints(m_d.reshape(-1, 1, 2), np.eye(3), self.dist, criteria=UNDISTORT_CRITERIA)
        m = m.reshape(-1, 2)
        r2 = np.sum(m * m, axis=1)
        xi = self.xi
        eta = (xi + np.sqrt(1.0 + (1.0 - xi * xi) * r2)) / (r2 + 1.0)
        return np.stack([eta * m[:, 0], eta * m[:, 1], eta - xi], axis=1)

    def in_image(self, uv: np.ndarray, margin_px: float) -> np.ndarray:
        uv = np.atleast_2d(uv)
        if self.model == "omni" and self.ring_px is not None:
            r = np.hypot(uv[:, 0] - self.K[0, 2], uv[:, 1] - self.K[1, 2])
            return (r >= self.ring_px[0] + margin_px) & (r <= self.ring_px[1] - margin_px)
        return ((uv[:, 0] >= margin_px) & (uv[:, 0] <= self.width - 1 - margin_px)
                & (uv[:, 1] >= margin_px) & (uv[:, 1] <= self.height - 1 - margin_px))

    def to_dict(self) -> dict:
        return {"name": self.name, "model": self.model, "width": self.width, "height": self.height,
                "K": self.K.tolist(), "dist": self.dist.tolist(), "xi": self.xi,
                "ring_px": None if self.ring_px is None else list(self.ring_px)}


def _pinhole_truth(name: str, width: int, height: int, hfov_deg: float, dcx: float, dcy: float,
                   dist: tuple[float, float, float, float], f_scale: float = 1.0) -> CameraTruth:
    cam = PinholeCamera.from_hfov(width, height, hfov_deg)
    K = np.array([[cam.fx * f_scale, 0.0, cam.cx + dcx], [0.0, cam.fy * f_scale, cam.cy + dcy], [0.0, 0.0, 1.0]])
    return CameraTruth(name, "pinhole", width, height, K, np.array(dist, dtype=np.float64))


def flir_a325() -> CameraTruth:
    """The thesis's mapping camera: FLIR A325, 320 x 240, 25 x 19 degrees; a principal point a few pixels off
    centre and a modest barrel distortion, so the calibration has something to find."""
    return _pinhole_truth("thermal", 320, 240, 25.0, 3.1, -2.4, (-0.16, 0.12, 0.0012, -0.0009))


@dataclass(frozen=True, eq=False)
class StereoTruth:
    left: CameraTruth
    right: CameraTruth
    R: np.ndarray  # left camera frame -> right camera frame: X_r = R X_l + T (OpenCV's stereoCalibrate)
    T: np.ndarray

    @property
    def baseline_m(self) -> float:
        return float(np.linalg.norm(self.T))


def thermal_stereo_pair() -> StereoTruth:
    """The project's thermal stereo pair (``STEREO_IR_DEFAULT``: 640 x 480, 50 degrees, 0.20 m baseline), with
    lens distortion and a small misalignment of the right camera (about 0.4 degrees)."""
    s = STEREO_IR_DEFAULT
    left = _pinhole_truth("left", s.width, s.height, s.hfov_deg, 2.2, -1.6, (-0.09, 0.05, 0.0008, -0.0005))
    right = _pinhole_truth("right", s.width, s.height, s.hfov_deg, -2.8, 1.1, (-0.085, 0.045, -0.0006, 0.0007),
                           f_scale=1.004)
    R = cv2.Rodrigues(np.array([0.004, -0.006, 0.002]))[0]
    T = -R @ np.array([s.baseline_m, 0.0, 0.0])  # right camera centre at +baseline along the left camera's x
    return StereoTruth(left, right, R, T)


def omni_ir() -> CameraTruth:
    """The simulator's omnidirectional thermal camera (``OMNI_IR_DEFAULT``): Mei model, xi 0.95, ring image."""
    s = OMNI_IR_DEFAULT
    m = OmniCamera.ring(s.width, s.height, s.xi, s.elevation_deg)
    r_in, r_out = (float(m.radius_of_elevation(math.radians(e))) for e in s.elevation_deg)
    K = np.array([[m.fx, 0.0, m.cx], [0.0, m.fy, m.cy], [0.0, 0.0, 1.0]])
    return CameraTruth("omni", "omni", m.width, m.height, K, np.zeros(4), m.xi, (r_in, r_out))


# -------------------------------------------------------------------------------------------- laser
@dataclass(frozen=True)
class LaserSpec:
    """Hokuyo UTM-30LX-like 2-D laser range finder (the issue's defaults; the thesis ran it at 1 degree)."""

    angle_min_deg: float = -135.0
    angle_max_deg: float = 135.0
    step_deg: float = 0.25
    range_min_m: float = 0.1
    range_max_m: float = 30.0
    range_noise_m: float = 0.01

    def angles(self) -> np.ndarray:
        n = int(round((self.angle_max_deg - self.angle_min_deg) / self.step_deg)) + 1
        return np.radians(self.angle_min_deg + self.step_deg * np.arange(n))

    def geometry(self) -> ScanGeometry:
        n = len(self.angles())
        return ScanGeometry(math.radians(self.angle_min_deg), math.radians(self.step_deg), n, self.range_min_m,
                            self.range_max_m, self.range_noise_m)


@dataclass(frozen=True, eq=False)
class CameraLaserTruth:
    """``P_L = phi @ P_C + delta`` (thesis eq. 4.6): camera optical frame to laser frame."""

    phi: np.ndarray
    delta: np.ndarray


def camera_laser_rig() -> CameraLaserTruth:
    """The laser 9 cm below, 4 cm behind and 2 cm left of the camera, turned by 1-2 degrees of misalignment."""
    nominal = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # optical (x r, y d, z f) -> laser
    phi = cv2.Rodrigues(np.array([0.02, -0.015, 0.03]))[0] @ nominal
    return CameraLaserTruth(phi, np.array([0.04, -0.02, 0.09]))


ROOM_M = (-3.0, 6.0, -4.0, 4.0)  # walls around the rig in the laser frame: x0, x1, y0, y1


def simulate_scan(laser: LaserSpec, board: Board, R_lb: np.ndarray, t_lb: np.ndarray, rng: np.random.Generator
                  ) -> tuple[np.ndarray, np.ndarray]:
    """One scan: ranges (M,) and which beams hit the board plate. ``R_lb, t_lb``: board frame to laser frame."""
    a = laser.angles()
    d = np.stack([np.cos(a), np.sin(a), np.zeros_like(a)], axis=1)
    # walls: nearest positive crossing of x = x0, x1 and y = y0, y1
    x0, x1, y0, y1 = ROOM_M
    with np.errstate(divide="ignore", invalid="ignore"):
        cand = np.stack([x0 / d[:, 0], x1 / d[:, 0], y0 / d[:, 1], y1 / d[:, 1]], axis=1)
    cand[~np.isfinite(cand) | (cand <= 0)] = np.inf
    r = cand.min(axis=1)
    # the board plate
    n = R_lb[:, 2]
    den = d @ n
    with np.errstate(divide="ignore", invalid="ignore"):
        s = (n @ t_lb) / den
    hit_pts = s[:, None] * d
    local = (hit_pts - t_lb) @ R_lb  # back into the board frame
    hit = (np.abs(den) > 1e-9) & (s > 0) & board.inside_plate(local) & (s < r)
    r = np.where(hit, s, r)
    r = r + rng.normal(0.0, laser.range_noise_m, size=r.shape)
    r = np.clip(r, laser.range_min_m, laser.range_max_m)
    return r, hit


# -------------------------------------------------------------------------------------------- heat
@dataclass(frozen=True)
class BoardHeat:
    """Temperatures of one heated view (degrees C)."""

    ambient_c: float
    white_c: float  # the paper between the dark squares, and the plate margin
    contrast_c: float  # dark squares are this much warmer
    hotspot_xy_m: tuple[float, float]  # lamp hot spot on the board, board frame
    hotspot_c: float
    hotspot_sigma_m: float
    diffusion_m: float  # sigma of the lateral heat spread


def random_heat(rng: np.random.Generator, board: Board, cooling: float) -> BoardHeat:
    """Heat for one view; ``cooling`` in [0, 1] is how far the board has cooled since the lamps went off."""
    x0, y0, x1, y1 = board.squares_extent()
    ambient = 21.0 + rng.uniform(-1.0, 1.0)
    return BoardHeat(
        ambient_c=ambient,
        white_c=ambient + rng.uniform(6.0, 9.0) * (1.0 - 0.4 * cooling),
        contrast_c=rng.uniform(4.0, 6.0) * (1.0 - 0.5 * cooling),
        hotspot_xy_m=(float(rng.uniform(x0, x1)), float(rng.uniform(y0, y1))),
        hotspot_c=float(rng.uniform(1.0, 3.0)),
        hotspot_sigma_m=float(rng.uniform(0.15, 0.3)),
        diffusion_m=float(rng.uniform(0.002, 0.004)),
    )


def tape_offsets(board: Board, sd_m: float, seed: int) -> np.ndarray | None:
    """Per square (squares_y, squares_x, 2), how far a hand-laid tape square sits off its place (metres, drawn
    from N(0, ``sd_m``) per axis, its own generator ``[seed, 77]``); None for ``sd_m`` 0 (a printed board). The
    TMF paper's board is "square-shaped aluminum-based tape" on paper: each square is cut and laid by hand."""
    if sd_m <= 0:
        return None
    return np.random.default_rng([int(seed), 77]).normal(0.0, sd_m, (board.squares_y, board.squares_x, 2))


def _coverage(lo: float, hi: float, n: int, origin: float) -> np.ndarray:
    """How much of each texel (n, one per mm from ``origin``) lies in [lo, hi): antialiased edges."""
    edges = origin + np.arange(n + 1) / TEXELS_PER_M
    return np.clip(np.minimum(edges[1:], hi) - np.maximum(edges[:-1], lo), 0.0, None) * TEXELS_PER_M


def board_temperature(board: Board, heat: BoardHeat, tape: np.ndarray | None = None
                      ) -> tuple[np.ndarray, tuple[float, float]]:
    """Temperature map of the plate (float32, one texel per mm) and the board-frame position of texel (0, 0);
    ``tape``: each dark square moved by its offset (:func:`tape_offsets`), painted with antialiased edges."""
    px0, py0, px1, py1 = board.plate_extent()
    w = int(round((px1 - px0) * TEXELS_PER_M))
    h = int(round((py1 - py0) * TEXELS_PER_M))
    xs = px0 + (np.arange(w) + 0.5) / TEXELS_PER_M
    ys = py0 + (np.arange(h) + 0.5) / TEXELS_PER_M
    s = board.square_m
    sx0, sy0, sx1, sy1 = board.squares_extent()
    i = np.floor((xs - sx0) / s).astype(int)
    j = np.floor((ys - sy0) / s).astype(int)
    in_x = (xs >= sx0) & (xs < sx1)
    in_y = (ys >= sy0) & (ys < sy1)
    dark = board.is_dark_square(i[None, :], j[:, None]) & in_x[None, :] & in_y[:, None]
    if tape is not None:
        cover = np.zeros((h, w), np.float32)
        for jj in range(board.squares_y):
            for ii in range(board.squares_x):
                if not board.is_dark_square(ii, jj):
                    continue
                dx, dy = tape[jj, ii]
                x_lo, y_lo = sx0 + ii * s + dx, sy0 + jj * s + dy
                cx_ = _coverage(x_lo, x_lo + s, w, px0)
                cy_ = _coverage(y_lo, y_lo + s, h, py0)
                cover = np.maximum(cover, np.outer(cy_, cx_).astype(np.float32))
        dark = cover
    temp = np.full((h, w), heat.white_c, np.float32) + np.float32(heat.contrast_c) * dark.astype(np.float32)
    sigma_tx = heat.diffusion_m * TEXELS_PER_M
    temp = cv2.GaussianBlur(temp, (0, 0), sigma_tx, borderType=cv2.BORDER_REPLICATE)
    gx, gy = np.meshgrid(xs - heat.hotspot_xy_m[0], ys - heat.hotspot_xy_m[1])
    temp += (heat.hotspot_c * np.exp(-(gx * gx + gy * gy) / (2 * heat.hotspot_sigma_m**2))).astype(np.float32)
    # texel centres sit half a texel in: sample coordinate = (x - px0) * TEXELS_PER_M - 0.5
    return temp, (px0, py0)


# -------------------------------------------------------------------------------------------- rendering
_RAYS: dict[tuple, np.ndarray] = {}


def _pixel_rays(cam: CameraTruth) -> np.ndarray:
    """Rays of every sub-pixel sample, (S, H, W, 3) float32 with S = SUPERSAMPLE**2 (cached per camera)."""
    key = (cam.model, cam.width, cam.height, cam.K.tobytes(), cam.dist.tobytes(), cam.xi)
    if key not in _RAYS:
        offs = (np.arange(SUPERSAMPLE) + 0.5) / SUPERSAMPLE - 0.5
        yy, xx = np.mgrid[0:cam.height, 0:cam.width].astype(np.float64)
        out = []
        for oy in offs:
            for ox in offs:
                uv = np.stack([(xx + ox).ravel(), (yy + oy).ravel()], axis=1)
                out.append(cam.lift(uv).reshape(cam.height, cam.width, 3).astype(np.float32))
        if len(_RAYS) > 8:
            _RAYS.clear()
        _RAYS[key] = np.stack(out)
    return _RAYS[key]


def _background(cam: CameraTruth, heat: BoardHeat, rng: np.random.Generator) -> np.ndarray:
    """The room behind the board: ambient with smooth variation and, sometimes, a hot lamp housing."""
    coarse = rng.normal(0.0, 0.6, size=(6, 8)).astype(np.float32)
    bg = cv2.resize(coarse, (cam.width, cam.height), interpolation=cv2.INTER_CUBIC) + np.float32(heat.ambient_c)
    if rng.random() < 0.5:
        cx, cy = rng.uniform(0, cam.width), rng.uniform(0, cam.height)
        r = rng.uniform(0.03, 0.08) * cam.width
        yy, xx = np.mgrid[0:cam.height, 0:cam.width]
        bg += (15.0 * np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2 * r * r))).astype(np.float32)
    return bg


@dataclass(frozen=True)
class SensorLook:
    noise_grey: float = 1.5  # temporal noise, grey levels (as the simulator's thermal cameras)
    column_noise_grey: float = 0.6  # fixed-pattern offsets per column
    optics_sigma_px: float = 0.7
    range_c: tuple[float, float] = THERMAL_RANGE_C


def _plate_outline(board: Board, n: int = 33) -> np.ndarray:
    """Points along the plate's edge (4 n, 3), board frame."""
    x0, y0, x1, y1 = board.plate_extent()
    u = np.linspace(0.0, 1.0, n)
    return np.concatenate([np.stack([x0 + (x1 - x0) * u, np.full(n, y0), np.zeros(n)], 1),
                           np.stack([x0 + (x1 - x0) * u, np.full(n, y1), np.zeros(n)], 1),
                           np.stack([np.full(n, x0), y0 + (y1 - y0) * u, np.zeros(n)], 1),
                           np.stack([np.full(n, x1), y0 + (y1 - y0) * u, np.zeros(n)], 1)])


def _board_window(cam: CameraTruth, board: Board, R: np.ndarray, t: np.ndarray) -> tuple[int, int, int, int]:
    """Pixel rows and columns [r0, r1) x [c0, c1) that can show the plate (its projected outline plus a margin)."""
    pc = _plate_outline(board) @ R.T + t
    if cam.model == "pinhole" and np.any(pc[:, 2] <= 1e-3):
        return 0, cam.height, 0, cam.width
    uv = cam.project(pc)
    c0, r0 = np.floor(uv.min(axis=0)).astype(int) - 3
    c1, r1 = np.ceil(uv.max(axis=0)).astype(int) + 4
    return max(r0, 0), min(r1, cam.height), max(c0, 0), min(c1, cam.width)


def render_view(cam: CameraTruth, board: Board, R: np.ndarray, t: np.ndarray, heat: BoardHeat,
                rng: np.random.Generator, look: SensorLook = SensorLook(), tape: np.ndarray | None = None
                ) -> np.ndarray:
    """Grey uint8 thermal image of the heated board at pose ``R, t`` (board frame to camera frame)."""
    bg = _background(cam, heat, rng)
    t_img = bg.copy()
    r0, r1, c0, c1 = _board_window(cam, board, R, t)
    if r1 > r0 and c1 > c0:
        rays = _pixel_rays(cam)[:, r0:r1, c0:c1]
        temp, (px0, py0) = board_temperature(board, heat, tape)
        n = R[:, 2].astype(np.float32)
        den = rays @ n
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.float32(n @ t) / den
        front = np.isfinite(s) & (s > 0)
        local = (rays * np.where(front, s, 0.0)[..., None] - t.astype(np.float32)) @ R.astype(np.float32)
        map_x = np.where(front, (local[..., 0] - px0) * TEXELS_PER_M - 0.5, -1e4).astype(np.float32)
        map_y = np.where(front, (local[..., 1] - py0) * TEXELS_PER_M - 0.5, -1e4).astype(np.float32)
        h, w = temp.shape
        inside = (map_x >= -0.5) & (map_x <= w - 0.5) & (map_y >= -0.5) & (map_y <= h - 0.5)
        samples = np.stack([cv2.remap(temp, map_x[k], map_y[k], cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
                            for k in range(len(rays))])
        cover = inside.mean(axis=0, dtype=np.float32)
        board_mean = np.where(inside, samples, 0.0).sum(axis=0, dtype=np.float32) / np.float32(len(rays))
        t_img[r0:r1, c0:c1] = board_mean + (1.0 - cover) * bg[r0:r1, c0:c1]
    t_img = cv2.GaussianBlur(t_img, (0, 0), look.optics_sigma_px)
    lo, hi = look.range_c
    grey = (t_img - lo) * (255.0 / (hi - lo))
    grey += rng.normal(0.0, look.noise_grey, size=grey.shape).astype(np.float32)
    grey += rng.normal(0.0, look.column_noise_grey, size=(1, cam.width)).astype(np.float32)
    img = np.clip(np.rint(grey), 0, 255).astype(np.uint8)
    if cam.model == "omni" and cam.ring_px is not None:
        yy, xx = np.mgrid[0:cam.height, 0:cam.width]
        r = np.hypot(xx - cam.K[0, 2], yy - cam.K[1, 2])
        img[(r < cam.ring_px[0]) | (r > cam.ring_px[1])] = 0
    return img


# -------------------------------------------------------------------------------------------- poses
def _rot(rx: float, ry: float, rz: float) -> np.ndarray:
    cx, sx, cy, sy, cz, sz = math.cos(rx), math.sin(rx), math.cos(ry), math.sin(ry), math.cos(rz), math.sin(rz)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    Rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    return Rz @ Ry @ Rx


@dataclass(frozen=True)
class PoseRange:
    distance_m: tuple[float, float]
    tilt_deg: float = 40.0  # pitch and yaw of the board out of the fronto-parallel pose
    roll_deg: float = 20.0
    margin_px: float = 4.0
    min_square_px: float = 0.0  # omni: the smallest square must be at least this long in the image


def _visible(cam: CameraTruth, board: Board, R: np.ndarray, t: np.ndarray, pr: PoseRange) -> bool:
    pc = _plate_outline(board, 9) @ R.T + t
    if cam.model == "pinhole" and np.any(pc[:, 2] < 0.05):
        return False
    centre = R @ board.centre() + t
    if float(R[:, 2] @ centre) <= 0.15 * np.linalg.norm(centre):  # the front face, seen at < ~80 degrees
        return False
    uv = cam.project(pc)
    if not np.all(cam.in_image(uv, pr.margin_px)):
        return False
    if pr.min_square_px > 0:
        c = cam.project(board.object_points() @ R.T + t)
        nx, ny = board.pattern_size
        g = c.reshape(ny, nx, 2)
        step = min(np.linalg.norm(np.diff(g, axis=1), axis=2).min(), np.linalg.norm(np.diff(g, axis=0), axis=2).min())
        if step < pr.min_square_px:
            return False
    return True


def _sample_pinhole_pose(cam: CameraTruth, board: Board, pr: PoseRange, rng: np.random.Generator
                         ) -> tuple[np.ndarray, np.ndarray]:
    z = rng.uniform(*pr.distance_m)
    uv = np.array([[rng.uniform(0.25, 0.75) * cam.width, rng.uniform(0.25, 0.75) * cam.height]])
    ray = cam.lift(uv)[0]
    centre = ray / ray[2] * z
    R = _rot(math.radians(rng.uniform(-pr.tilt_deg, pr.tilt_deg)), math.radians(rng.uniform(-pr.tilt_deg, pr.tilt_deg)),
             math.radians(rng.uniform(-pr.roll_deg, pr.roll_deg)))
    return R, centre - R @ board.centre()


def _sample_omni_pose(cam: CameraTruth, board: Board, pr: PoseRange, rng: np.random.Generator
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Board around the mirror axis (optical z points down), facing the camera, then tilted."""
    phi = rng.uniform(0, 2 * math.pi)
    e = math.radians(rng.uniform(-40.0, 8.0))
    d = np.array([math.cos(e) * math.cos(phi), math.cos(e) * math.sin(phi), -math.sin(e)])
    centre = d * rng.uniform(*pr.distance_m)
    down = np.array([0.0, 0.0, 1.0])
    x_b = np.cross(down, d)
    x_b /= np.linalg.norm(x_b)
    y_b = np.cross(d, x_b)
    base = np.stack([x_b, y_b, d], axis=1)  # board z points away from the camera
    R = base @ _rot(math.radians(rng.uniform(-pr.tilt_deg, pr.tilt_deg)),
                    math.radians(rng.uniform(-pr.tilt_deg, pr.tilt_deg)),
                    math.radians(rng.uniform(-pr.roll_deg, pr.roll_deg)))
    return R, centre - R @ board.centre()


def sample_poses(n: int, rng: np.random.Generator, sample: Callable[[], tuple[np.ndarray, np.ndarray]],
                 accept: Callable[[np.ndarray, np.ndarray], bool], max_tries: int = 20000
                 ) -> list[tuple[np.ndarray, np.ndarray]]:
    out: list[tuple[np.ndarray, np.ndarray]] = []
    for _ in range(max_tries):
        if len(out) == n:
            return out
        R, t = sample()
        if accept(R, t):
            out.append((R, t))
    raise RuntimeError(f"could only place {len(out)} of {n} board poses in view; widen the pose range")


# -------------------------------------------------------------------------------------------- view sets
@dataclass
class ViewSet:
    """Rendered calibration views and the simulator's truth behind them."""

    kind: str  # "intrinsics" | "stereo" | "omni" | "camera-laser"
    names: list[str]
    images: list[np.ndarray]  # the (left) camera
    cameras: dict[str, CameraTruth]
    poses: list[tuple[np.ndarray, np.ndarray]]  # board frame -> (left) camera frame
    right_images: list[np.ndarray] | None = None
    stereo: StereoTruth | None = None
    laser: LaserSpec | None = None
    laser_truth: CameraLaserTruth | None = None
    scans: list[np.ndarray] = field(default_factory=list)
    board_hits: list[np.ndarray] = field(default_factory=list)  # per scan: True where the beam hit the board
    board: Board = THESIS_BOARD

    def truth_dict(self) -> dict:
        """The truth as JSON-ready data (``truth.json`` beside saved views)."""
        out: dict = {"kind": self.kind, "cameras": {k: c.to_dict() for k, c in self.cameras.items()},
                     "poses": [{"R": R.tolist(), "t": t.tolist()} for R, t in self.poses]}
        if self.stereo is not None:
            out["stereo"] = {"R": self.stereo.R.tolist(), "T": self.stereo.T.tolist()}
        if self.laser_truth is not None:
            out["camera_to_laser"] = {"phi": self.laser_truth.phi.tolist(), "delta": self.laser_truth.delta.tolist()}
        return out

    def as_input(self, source: str = "") -> ViewInput:
        """The views as the calibration reads them, with the truth attached."""
        return ViewInput(self.kind, list(self.names), self.images, right_images=self.right_images,
                         scans=self.scans or None, scan_geometry=None if self.laser is None else self.laser.geometry(),
                         windows=[None] * len(self.scans) if self.scans else None, truth=self.truth_dict(),
                         source=source)


def _heat_sequence(n: int, rng: np.random.Generator, board: Board) -> list[BoardHeat]:
    """The board is re-heated every 8 views and cools in between."""
    return [random_heat(rng, board, cooling=(k % 8) / 8.0) for k in range(n)]


def _bar(n: int, desc: str, progress: bool) -> tqdm:
    return tqdm(total=n, desc=desc, unit="view", disable=not progress, leave=False)


def _render_all(cam: CameraTruth, board: Board, poses: list[tuple[np.ndarray, np.ndarray]], heats: list[BoardHeat],
                rng: np.random.Generator, bar: tqdm, look: SensorLook = SensorLook(),
                tape: np.ndarray | None = None) -> list[np.ndarray]:
    out = []
    for (R, t), h in zip(poses, heats, strict=True):
        out.append(render_view(cam, board, R, t, h, rng, look, tape))
        bar.update(1)
    return out


def intrinsic_views(n: int, seed: int, cam: CameraTruth | None = None, board: Board = THESIS_BOARD,
                    poses: PoseRange | None = None, progress: bool = False, look: SensorLook = SensorLook()
                    ) -> ViewSet:
    cam = cam or flir_a325()
    rng = np.random.default_rng(seed)
    pr = poses or PoseRange(distance_m=(1.3, 2.6))
    ps = sample_poses(n, rng, lambda: _sample_pinhole_pose(cam, board, pr, rng),
                      lambda R, t: _visible(cam, board, R, t, pr))
    heats = _heat_sequence(n, rng, board)
    with _bar(n, "render views", progress) as bar:
        images = _render_all(cam, board, ps, heats, rng, bar, look)
    return ViewSet("intrinsics", [f"view_{k:03d}.png" for k in range(n)], images, {cam.name: cam}, ps, board=board)


def stereo_views(n: int, seed: int, rig: StereoTruth | None = None, board: Board = THESIS_BOARD,
                 poses: PoseRange | None = None, progress: bool = False, look: SensorLook = SensorLook(),
                 tape_sd_m: float = 0.0) -> ViewSet:
    """``look``: the cameras' blur and noise; ``tape_sd_m``: hand-laid squares (:func:`tape_offsets`)."""
    rig = rig or thermal_stereo_pair()
    tape = tape_offsets(board, tape_sd_m, seed)
    rng = np.random.default_rng(seed)
    pr = poses or PoseRange(distance_m=(1.0, 2.2), tilt_deg=35.0)

    def both(R: np.ndarray, t: np.ndarray) -> bool:
        return _visible(rig.left, board, R, t, pr) and _visible(rig.right, board, rig.R @ R, rig.R @ t + rig.T, pr)

    ps = sample_poses(n, rng, lambda: _sample_pinhole_pose(rig.left, board, pr, rng), both)
    heats = _heat_sequence(n, rng, board)
    with _bar(2 * n, "render views", progress) as bar:
        left = _render_all(rig.left, board, ps, heats, rng, bar, look, tape)
        right = _render_all(rig.right, board, [(rig.R @ R, rig.R @ t + rig.T) for R, t in ps], heats, rng, bar, look,
                            tape)
    return ViewSet("stereo", [f"{k:03d}" for k in range(n)], left, {"left": rig.left, "right": rig.right}, ps,
                   right_images=right, stereo=rig, board=board)


def omni_views(n: int, seed: int, cam: CameraTruth | None = None, board: Board = THESIS_BOARD,
               poses: PoseRange | None = None, progress: bool = False, look: SensorLook = SensorLook(),
               tape_sd_m: float = 0.0) -> ViewSet:
    """``look``: the camera's blur and noise; ``tape_sd_m``: hand-laid squares (:func:`tape_offsets`)."""
    cam = cam or omni_ir()
    tape = tape_offsets(board, tape_sd_m, seed)
    rng = np.random.default_rng(seed)
    pr = poses or PoseRange(distance_m=(0.35, 0.6), tilt_deg=30.0, roll_deg=20.0, margin_px=3.0, min_square_px=7.0)
    ps = sample_poses(n, rng, lambda: _sample_omni_pose(cam, board, pr, rng),
                      lambda R, t: _visible(cam, board, R, t, pr))
    heats = _heat_sequence(n, rng, board)
    with _bar(n, "render views", progress) as bar:
        images = _render_all(cam, board, ps, heats, rng, bar, look, tape)
    return ViewSet("omni", [f"view_{k:03d}.png" for k in range(n)], images, {cam.name: cam}, ps, board=board)


def camera_laser_views(n: int, seed: int, cam: CameraTruth | None = None, rig: CameraLaserTruth | None = None,
                       laser: LaserSpec | None = None, board: Board = THESIS_BOARD, poses: PoseRange | None = None,
                       min_hits: int = 25, progress: bool = False) -> ViewSet:
    """Board poses that the camera sees whole and the laser's scan plane cuts with at least ``min_hits`` beams."""
    cam = cam or flir_a325()
    rig = rig or camera_laser_rig()
    laser = laser or LaserSpec()
    rng = np.random.default_rng(seed)
    pr = poses or PoseRange(distance_m=(1.5, 2.8), tilt_deg=40.0)
    angles = laser.angles()

    def hits(R: np.ndarray, t: np.ndarray) -> int:
        R_l, t_l = rig.phi @ R, rig.phi @ t + rig.delta
        n_l = R_l[:, 2]
        d = np.stack([np.cos(angles), np.sin(angles), np.zeros_like(angles)], axis=1)
        den = d @ n_l
        with np.errstate(divide="ignore", invalid="ignore"):
            s = (n_l @ t_l) / den
        local = (s[:, None] * d - t_l) @ R_l
        return int(np.count_nonzero((s > 0) & np.isfinite(s) & board.inside_plate(local)))

    ps = sample_poses(n, rng, lambda: _sample_pinhole_pose(cam, board, pr, rng),
                      lambda R, t: _visible(cam, board, R, t, pr) and hits(R, t) >= min_hits)
    heats = _heat_sequence(n, rng, board)
    with _bar(n, "render views", progress) as bar:
        images = _render_all(cam, board, ps, heats, rng, bar)
    scans, board_hits = [], []
    for R, t in ps:
        r, hit = simulate_scan(laser, board, rig.phi @ R, rig.phi @ t + rig.delta, rng)
        scans.append(r)
        board_hits.append(hit)
    return ViewSet("camera-laser", [f"view_{k:03d}.png" for k in range(n)], images, {cam.name: cam}, ps, laser=laser,
                   laser_truth=rig, scans=scans, board_hits=board_hits, board=board)


RENDERERS = {"intrinsics": intrinsic_views, "stereo": stereo_views, "omni": omni_views,
             "camera-laser": camera_laser_views}
