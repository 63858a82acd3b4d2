"""Extrinsic calibration of a camera against a 2-D laser range finder after Zhang and Pless (Haider sec. 4.2).

Frames: camera optical frame (x right, y down, z forward); laser frame x forward, y left, z up,
the scan in its z = 0 plane (ROS's convention for a planar laser). The unknown is the thesis's
eq. 4.6, ``P_L = Phi P_C + Delta``.

1. The board plane in the camera frame from the board's pose (``solvePnP``): ``N = (r3 . t) r3``
   with r3 the board normal, so ``N . P_C = |N|^2`` for every point on the board (eq. 4.7-4.8).
2. A laser point ``P_L = (x, y, 0)`` on the board satisfies ``N . Phi^-1 (P_L - Delta) = |N|^2``
   (eq. 4.9), i.e. ``N . H (x, y, 1) = |N|^2`` with ``H = Phi^-1 [e1 e2 -Delta]`` (eq. 4.10; the
   thesis's H has Zhang and Pless's laser plane y = 0, here z = 0). Linear least squares for the
   9 entries of H (each row divided by |N|, so residuals are metres), then
   ``Phi^-1 = [h1, h2, h1 x h2]``, its nearest rotation in the Frobenius norm (SVD), and
   ``Delta = -Phi h3``.
3. Levenberg-Marquardt (``scipy.optimize.least_squares(method="lm")``) on the point-to-plane
   distances ``n_i . Phi^T (P_L - Delta) - |N_i|`` (eq. 4.11) over rotation vector and translation.
4. The joint refinement of eq. 4.13: intrinsics, lens distortion, every board pose, Phi and
   Delta together, minimising ``sum d^2 + alpha sum |p - p~|^2``. Written as
   ``sum (d / sigma_d)^2 + sum (|p - p~| / sigma_px)^2`` with sigma_d the laser's range noise and
   sigma_px the corner noise (the RMS reprojection of the intrinsic calibration), so
   ``alpha = sigma_d^2 / sigma_px^2`` makes both terms count by their own noise.

Degenerate input is refused: with board normals that do not span three directions (all boards
parallel, or all turned about one axis only) one component of H is unobserved.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np
from scipy.optimize import least_squares
from scipy.spatial.transform import Rotation

from perception.calibration import CalibrationError
from perception.calibration.board import Board

MIN_VIEWS = 5  # H has 9 unknowns and a line of laser points on one board gives 2 independent equations
MIN_POINTS = 10  # laser points on the board for a view to count
MIN_NORMAL_SINGULAR = 0.05  # smallest singular value of the stacked unit normals / sqrt(views)


@dataclass(frozen=True)
class ScanGeometry:
    """Beam angles and limits of a planar laser scan (ROS ``sensor_msgs/LaserScan`` fields)."""

    angle_min_rad: float
    angle_increment_rad: float
    n_beams: int
    range_min_m: float = 0.1
    range_max_m: float = 30.0
    range_noise_m: float = 0.01

    def angles(self) -> np.ndarray:
        return self.angle_min_rad + self.angle_increment_rad * np.arange(self.n_beams)

    def points(self, ranges: np.ndarray, index: np.ndarray | None = None) -> np.ndarray:
        """Points (M, 3) in the laser frame (z = 0) of the beams ``index`` (all by default)."""
        a = self.angles()
        r = np.asarray(ranges, dtype=np.float64)
        if index is not None:
            a, r = a[index], r[index]
        return np.stack([r * np.cos(a), r * np.sin(a), np.zeros_like(a)], axis=1)


# -------------------------------------------------------------------------------------------- geometry
def nearest_rotation(M: np.ndarray) -> np.ndarray:
    """The rotation closest to ``M`` in the Frobenius norm (SVD, with the sign fixed so det = +1)."""
    U, _, Vt = np.linalg.svd(np.asarray(M, dtype=np.float64))
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(U @ Vt)) or 1.0])
    return U @ D @ Vt


def board_plane(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Zhang-Pless plane vector N of a board at pose (R, t) in the camera frame: normal times distance."""
    r3 = np.asarray(R, dtype=np.float64)[:, 2]
    return float(r3 @ np.ravel(t)) * r3


def rotation_angle_deg(Ra: np.ndarray, Rb: np.ndarray) -> float:
    return float(np.degrees(Rotation.from_matrix(Ra @ Rb.T).magnitude()))


def point_plane_distances(phi: np.ndarray, delta: np.ndarray, planes: list[np.ndarray],
                          points: list[np.ndarray]) -> np.ndarray:
    """Signed distances (m) of every laser point, brought into the camera frame, from its board's plane (eq. 4.11)."""
    out = []
    for N, P in zip(planes, points, strict=True):
        d = np.linalg.norm(N)
        pc = (P - delta) @ phi  # rows: phi^T (P_L - delta)
        out.append(pc @ (N / d) - d)
    return np.concatenate(out) if out else np.zeros(0)


def normal_spread(planes: list[np.ndarray]) -> float:
    """Smallest singular value of the stacked unit normals over sqrt(views): 0 when they miss a direction."""
    n = np.array([N / np.linalg.norm(N) for N in planes])
    return float(np.linalg.svd(n, compute_uv=False)[-1] / np.sqrt(len(n)))


def check_planes(planes: list[np.ndarray]) -> None:
    s = normal_spread(planes)
    if s < MIN_NORMAL_SINGULAR:
        raise CalibrationError(
            f"camera-laser: degenerate poses: the board normals of the {len(planes)} views do not span three "
            f"directions (smallest singular value {s:.3f}, at least {MIN_NORMAL_SINGULAR} needed); tilt the board "
            f"about both its horizontal and its vertical axis across the views")


def linear_solution(planes: list[np.ndarray], points: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Zhang-Pless closed form: (Phi, Delta, H); Phi is the nearest rotation to the least-squares estimate."""
    rows, rhs = [], []
    for N, P in zip(planes, points, strict=True):
        d = np.linalg.norm(N)
        n = N / d
        p = np.column_stack([P[:, 0], P[:, 1], np.ones(len(P))])
        rows.append(np.einsum("mj,k->mjk", p, n).reshape(len(P), 9))  # kron(p, n): vec(H) column by column
        rhs.append(np.full(len(P), d))
    A, b = np.concatenate(rows), np.concatenate(rhs)
    sv = np.linalg.svd(A, compute_uv=False)
    if sv[-1] < 1e-9 * sv[0]:
        raise CalibrationError("camera-laser: degenerate poses: the laser lines and board planes leave the "
                               "camera-to-laser transform undetermined (rank-deficient linear system)")
    h = np.linalg.lstsq(A, b, rcond=None)[0]
    H = h.reshape(3, 3).T  # columns h1, h2, h3
    phi_inv = np.column_stack([H[:, 0], H[:, 1], np.cross(H[:, 0], H[:, 1])])
    phi = nearest_rotation(phi_inv).T
    delta = -phi @ H[:, 2]
    return phi, delta, H


def refine_point_plane(phi: np.ndarray, delta: np.ndarray, planes: list[np.ndarray], points: list[np.ndarray]
                       ) -> tuple[np.ndarray, np.ndarray]:
    """Levenberg-Marquardt on the point-to-plane distances (eq. 4.11)."""
    def resid(x: np.ndarray) -> np.ndarray:
        return point_plane_distances(Rotation.from_rotvec(x[:3]).as_matrix(), x[3:], planes, points)

    x0 = np.concatenate([Rotation.from_matrix(phi).as_rotvec(), delta])
    x = least_squares(resid, x0, method="lm", xtol=1e-12, ftol=1e-12).x
    return Rotation.from_rotvec(x[:3]).as_matrix(), x[3:].copy()


@dataclass
class JointResult:
    K: np.ndarray
    dist: np.ndarray
    rvecs: list[np.ndarray]
    tvecs: list[np.ndarray]
    phi: np.ndarray
    delta: np.ndarray


def refine_joint(K: np.ndarray, dist: np.ndarray, rvecs: list[np.ndarray], tvecs: list[np.ndarray], phi: np.ndarray,
                 delta: np.ndarray, object_points: np.ndarray, image_points: list[np.ndarray],
                 laser_points: list[np.ndarray], sigma_px: float, sigma_m: float, refine_intrinsics: bool = True
                 ) -> JointResult:
    """Eq. 4.13: intrinsics, distortion, board poses and the camera-laser transform together (LM).

    ``refine_intrinsics=False`` keeps K and the distortion fixed: for intrinsics from a separate, better
    conditioned calibration, which the camera-laser views (all near the laser's plane) would only degrade."""
    nv = len(rvecs)
    obj = np.ascontiguousarray(object_points, dtype=np.float64)
    img = [np.asarray(p, np.float64).reshape(-1, 2) for p in image_points]
    intr0 = np.concatenate([[K[0, 0], K[1, 1], K[0, 2], K[1, 2]], np.ravel(dist)[:4]])
    n_in = 8 if refine_intrinsics else 0

    def unpack(x: np.ndarray):
        intr = x[:8] if refine_intrinsics else intr0
        Kx = np.array([[intr[0], 0.0, intr[2]], [0.0, intr[1], intr[3]], [0.0, 0.0, 1.0]])
        poses = x[n_in:n_in + 6 * nv].reshape(nv, 6)
        rot = Rotation.from_rotvec(x[n_in + 6 * nv:n_in + 3 + 6 * nv]).as_matrix()
        return Kx, intr[4:8], poses, rot, x[n_in + 3 + 6 * nv:n_in + 6 + 6 * nv]

    def resid(x: np.ndarray) -> np.ndarray:
        Kx, dx, poses, rot, dl = unpack(x)
        out = []
        planes = []
        for k in range(nv):
            rv, tv = poses[k, :3], poses[k, 3:]
            proj, _ = cv2.projectPoints(obj, rv, tv, Kx, dx)
            out.append((proj.reshape(-1, 2) - img[k]).ravel() / sigma_px)
            planes.append(board_plane(cv2.Rodrigues(rv)[0], tv))
        out.append(point_plane_distances(rot, dl, planes, laser_points) / sigma_m)
        return np.concatenate(out)

    x0 = np.concatenate([intr0[:n_in],
                         np.concatenate([np.concatenate([np.ravel(r), np.ravel(t)]) for r, t in zip(rvecs, tvecs,
                                                                                                   strict=True)]),
                         Rotation.from_matrix(phi).as_rotvec(), np.ravel(delta)])
    x = least_squares(resid, x0, method="lm", x_scale="jac").x
    Kx, dx, poses, rot, dl = unpack(x)
    return JointResult(Kx, dx.copy(), [p[:3].copy() for p in poses], [p[3:].copy() for p in poses], rot, dl.copy())


# -------------------------------------------------------------------------------------------- scans
def find_board_segment(ranges: np.ndarray, geom: ScanGeometry, board: Board,
                       window_rad: tuple[float, float] | None = None) -> np.ndarray | None:
    """Indices of the beams that hit the board, or None.

    The scan is cut into runs of neighbouring beams without a range jump; a board run is straight
    (line-fit RMS under 3 sigma), between 0.1 m and the plate's diagonal long, and nearer than the
    beams beside it. Of those the one nearest the scanner's forward beam wins (the thesis assumes
    the centre beam hits the board). ``window_rad`` limits the search to a range of beam angles. The
    first and last beam of the run are dropped: on a real scanner they are mixed returns from the
    board's edge and the background.
    """
    r = np.asarray(ranges, dtype=np.float64)
    a = geom.angles()
    valid = np.isfinite(r) & (r > geom.range_min_m) & (r < geom.range_max_m * 0.999)
    if window_rad is not None:
        valid &= (a >= min(window_rad)) & (a <= max(window_rad))
    jump = max(0.1, 8.0 * geom.range_noise_m)
    breaks = np.ones(len(r), dtype=bool)
    breaks[1:] = ~valid[1:] | ~valid[:-1] | (np.abs(np.diff(r)) > jump)
    starts = np.flatnonzero(breaks)
    ends = np.append(starts[1:], len(r))
    x0, y0, x1, y1 = board.plate_extent()
    diag = float(np.hypot(x1 - x0, y1 - y0))
    best, best_angle = None, np.inf
    for s, e in zip(starts, ends, strict=True):
        idx = np.arange(s, e)
        idx = idx[valid[idx]]
        if len(idx) < MIN_POINTS + 2:
            continue
        p = geom.points(r, idx)[:, :2]
        chord = float(np.linalg.norm(p[-1] - p[0]))
        c = p - p.mean(axis=0)
        rms = float(np.sqrt(np.linalg.svd(c, compute_uv=False)[-1] ** 2 / len(p)))
        in_front = all(not (0 <= j < len(r)) or not valid[j] or r[j] > r[k] + jump / 2
                       for j, k in ((s - 1, s), (e, e - 1))) if window_rad is None else True
        if 0.1 <= chord <= diag + 0.05 and rms <= 3.0 * geom.range_noise_m and in_front:
            ang = float(abs(np.mean(a[idx])))
            if ang < best_angle:
                best, best_angle = idx[1:-1], ang
    return best


# -------------------------------------------------------------------------------------------- the whole chain
@dataclass
class Stage:
    name: str
    phi: np.ndarray
    delta: np.ndarray
    point_plane_mm: float  # mean |distance| of the laser points from their planes


@dataclass
class CameraLaserResult:
    phi: np.ndarray
    delta: np.ndarray
    K: np.ndarray  # intrinsics after the joint refinement
    dist: np.ndarray
    K_initial: np.ndarray
    dist_initial: np.ndarray
    point_plane_mm: float  # final, mean |distance| (the thesis's "average Euclidean distance error")
    point_plane_rms_mm: float
    reprojection_px: float  # mean corner distance after the joint refinement
    stages: list[Stage]
    names: list[str]
    n_points: int
    normal_spread: float
    alpha: float  # the weight of eq. 4.13 (sigma_d^2 / sigma_px^2, in m^2 / px^2)
    planes: list[np.ndarray] = field(default_factory=list)


def calibrate_camera_laser(image_points: list[np.ndarray], laser_points: list[np.ndarray], board: Board,
                           K: np.ndarray, dist: np.ndarray, names: list[str], sigma_px: float, sigma_m: float,
                           joint: bool = True, refine_intrinsics: bool = True) -> CameraLaserResult:
    """The whole chain over the views where both the board corners and its laser points were found."""
    if len(image_points) < MIN_VIEWS:
        raise CalibrationError(f"camera-laser: {len(image_points)} views with both the board's corners and its "
                               f"laser points; at least {MIN_VIEWS} are needed")
    obj = board.object_points()
    rvecs, tvecs, planes = [], [], []
    for name, pts in zip(names, image_points, strict=True):
        ok, rv, tv = cv2.solvePnP(obj, np.asarray(pts, np.float64).reshape(-1, 1, 2), K, dist)
        if not ok:
            raise CalibrationError(f"camera-laser: no board pose for {name}")
        rvecs.append(rv.ravel())
        tvecs.append(tv.ravel())
        planes.append(board_plane(cv2.Rodrigues(rv)[0], tv))
    check_planes(planes)

    def stage(name: str, phi: np.ndarray, delta: np.ndarray, pl: list[np.ndarray]) -> Stage:
        d = point_plane_distances(phi, delta, pl, laser_points)
        return Stage(name, phi, delta, 1000.0 * float(np.abs(d).mean()))

    phi, delta, _ = linear_solution(planes, laser_points)
    stages = [stage("linear + nearest rotation", phi, delta, planes)]
    phi, delta = refine_point_plane(phi, delta, planes, laser_points)
    stages.append(stage("point-to-plane LM (eq. 4.11)", phi, delta, planes))
    K1, d1 = K, np.ravel(dist)[:4]
    if joint:
        j = refine_joint(K, d1, rvecs, tvecs, phi, delta, obj, image_points, laser_points, sigma_px, sigma_m,
                         refine_intrinsics)
        K1, d1, rvecs, tvecs, phi, delta = j.K, j.dist, j.rvecs, j.tvecs, j.phi, j.delta
        planes = [board_plane(cv2.Rodrigues(r)[0], t) for r, t in zip(rvecs, tvecs, strict=True)]
        stages.append(stage("joint with reprojection (eq. 4.13)", phi, delta, planes))
    dists = point_plane_distances(phi, delta, planes, laser_points)
    reproj = [np.linalg.norm(cv2.projectPoints(obj, r, t, K1, d1)[0].reshape(-1, 2) - np.reshape(p, (-1, 2)), axis=1)
              for r, t, p in zip(rvecs, tvecs, image_points, strict=True)]
    return CameraLaserResult(phi, delta, K1, d1, K, np.ravel(dist)[:4], 1000.0 * float(np.abs(dists).mean()),
                             1000.0 * float(np.sqrt(np.mean(dists ** 2))), float(np.concatenate(reproj).mean()),
                             stages, list(names), int(sum(len(p) for p in laser_points)), normal_spread(planes),
                             sigma_m ** 2 / sigma_px ** 2, planes)
