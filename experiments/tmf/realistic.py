"""The TMF experiment's ``realistic`` sensor profile: the error sources the paper names, each from a physical model.

``experiment tmf --profile realistic`` (or ``[tmf] profile = "realistic"`` in the scenario). ``ideal`` (the
default) is the experiment as before, bit for bit: exact cameras, the robots' true poses, one instant for both
robots, people as two vertical cylinders under a box. ``realistic`` adds, each switchable on its own
(``--sources``, :meth:`RealisticProfile.only`):

* ``calibration`` (:class:`LabCalibration`): the estimators do not know the cameras' true intrinsics and the pair's
  extrinsics; they get what the project's own calibration (:func:`app.calibrate_command.calibrate`, the
  ``target-tracker calibrate stereo|omni`` code) finds on heated-checkerboard views of the simulator's own cameras,
  rendered with the scene cameras' blur and noise, at a lab's view count. The stereo pair's images are rectified
  with that estimate (``cv2.stereoRectify``, ``cv2.initUndistortRectifyMap``), as a real pipeline does, so its lens
  and alignment errors reach the images; the ring camera's estimate (K, xi) replaces the truth in the estimators.
* ``pose`` (:class:`PoseSurvey`): each static robot's pose is its survey (floor marks), not the truth.
* ``skew`` (:class:`TimeSkew`): the O-D robot's frame is taken a little later or earlier than the stereo pair's.
* ``body`` (:class:`sim_fixtures.world.HumanBodyModel`): tapered, bent legs, a coat, a bag, clothes cooler than
  skin with the temperature varying over the body, and quiet-stance sway.
* ``optics`` (:class:`ThermalOptics`): the lens's blur, the detector's fixed-pattern (spatial) noise, and an
  optional lower resolution.

Every draw (the calibration views, the survey error, the skew, the person) comes from the scenario seed, so a run
is deterministic and each drawn trial (:mod:`experiments.tmf.trials`, a new seed) is a new lab set-up.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields
from typing import Any

import cv2
import numpy as np

from sim_fixtures.validate import TMF_PROFILES
from sim_fixtures.world import HumanBodyModel

PROFILES = TMF_PROFILES  # the scenario's [tmf] profile is checked against them when it loads
SOURCES = ("calibration", "pose", "skew", "body", "optics")
GREY_PER_K = 255.0 / 30.0  # the simulator's thermal cameras map 14-44 degC to grey levels 0-255
SIM_BLUR_SIGMA_PX = 1.1  # the simulator's own lens blur of the stereo images (sim_fixtures.sensors)


def _check_numbers(obj: Any, positive: tuple[str, ...] = ()) -> None:
    for f in fields(obj):
        v = getattr(obj, f.name)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            continue
        if not math.isfinite(v) or v < 0 or (f.name in positive and v <= 0):
            need = "> 0" if f.name in positive else ">= 0"
            raise ValueError(f"{type(obj).__name__}.{f.name} must be a finite number {need}, got {v!r}")


@dataclass(frozen=True)
class LabCalibration:
    """The calibration a lab would run: ``views`` heated-checkerboard views per camera (Zhang's method needs >= 5;
    labs take 15-25, the thesis 20, the paper does not say), rendered through each simulated camera's true (ideal)
    model with ``blur_sigma_px`` of lens blur and ``noise_grey`` temporal and ``column_noise_grey`` column noise
    (the scene cameras' own: 1.1 px, 1.5 grey levels = 0.18 K, 0.6 grey). The board heats and cools as in the
    thesis (:mod:`sim_fixtures.calibration_views`: diffusion across the square edges, an uneven lamp hot spot, the
    board cooling between re-heats). The paper's board is aluminium tape squares on paper: each square is cut and
    laid by hand, ``tape_sd_m`` off its place per axis (0.5 mm: a careful hand with a ruler), while the calibration
    assumes the perfect grid. The stereo pair and the ring camera are each calibrated on their own views
    (``omni``: Mei's K and xi, no distortion terms, the model the estimators use). Typical heated-board
    reprojection errors are 0.2-0.5 px; what this gives is reported (``calibration`` in the result)."""

    views: int = 20
    tape_sd_m: float = 0.0005
    blur_sigma_px: float = 1.1
    noise_grey: float = 1.5
    column_noise_grey: float = 0.6

    def __post_init__(self) -> None:
        if isinstance(self.views, bool) or not isinstance(self.views, int) or self.views < 6:
            raise ValueError(f"LabCalibration.views must be an integer >= 6, got {self.views!r}")
        _check_numbers(self, positive=("blur_sigma_px",))


@dataclass(frozen=True)
class PoseSurvey:
    """The static robots' poses from a floor survey: each robot's position is marked and taped to ``xy_sd_m`` per
    axis (a tape or a laser distance meter over 2-3 m: +-3-5 mm), its heading from two marks 0.5 m apart on the
    base, each to 2 mm: ``atan(sqrt(2) * 2 mm / 500 mm)`` = 0.32 degrees (``yaw_sd_deg``). Drawn once per robot
    and trial (the rigs do not move)."""

    xy_sd_m: float = 0.005
    yaw_sd_deg: float = 0.32

    def __post_init__(self) -> None:
        _check_numbers(self)


@dataclass(frozen=True)
class TimeSkew:
    """The residual between "the same time" on two robots: each camera free-runs at ``frame_rate_hz`` (30 Hz
    thermal cores, e.g. FLIR A3xx / Boson), so the O-D robot's frame nearest the stereo pair's lies uniformly
    within half a frame period of it, and the two robots' clocks agree to ``clock_sd_s`` (NTP over a WLAN: a few
    to ten milliseconds). One draw per trial: free-running cameras keep their phase."""

    frame_rate_hz: float = 30.0
    clock_sd_s: float = 0.010

    def __post_init__(self) -> None:
        _check_numbers(self, positive=("frame_rate_hz",))


@dataclass(frozen=True)
class ThermalOptics:
    """The thermal camera's optics and detector beyond what the simulator renders.

    ``lens_mtf_nyquist``: an uncooled LWIR lens (f/1.0-1.2, germanium or chalcogenide) with a 12-17 um pixel has an
    MTF of about 0.2-0.3 at the detector's Nyquist frequency; a Gaussian blur of sd ``s`` px has MTF
    ``exp(-2 pi^2 s^2 f^2)``, so 0.3 at ``f = 0.5`` is s = 0.50 px. The simulator blurs by 1.1 px already, more than
    that, so the extra blur is ``sqrt(max(0, s^2 - 1.1^2))`` = 0 here: the lens adds nothing the simulator lacks.
    ``netd_k``: temporal noise (NETD; FLIR Lepton / Boson: < 50 mK); the simulator's 1.5 grey levels (0.18 K) are
    more already, so it adds only what it lacks. ``fpn_k`` / ``column_fpn_k``: the fixed-pattern (spatial) noise
    left after the shutter's flat-field correction, per pixel and per column, of the order of the NETD (a pattern
    drawn once per camera and trial). ``resolution``: None keeps 640 x 480 (the paper's images); (320, 240) a
    Boson-320 / A325 class core; (160, 120) a Lepton, the stress case. Below 640 x 480 the ring camera's
    heated-board views show the thesis's 50 mm squares too small for the corner detector, so a lower resolution
    runs without the ``calibration`` source only.
    """

    lens_mtf_nyquist: float = 0.3
    netd_k: float = 0.05
    fpn_k: float = 0.05
    column_fpn_k: float = 0.02
    resolution: tuple[int, int] | None = None

    def __post_init__(self) -> None:
        _check_numbers(self)
        if not 0.0 < self.lens_mtf_nyquist < 1.0:
            raise ValueError(f"ThermalOptics.lens_mtf_nyquist must be in (0, 1), got {self.lens_mtf_nyquist!r}")
        r = self.resolution
        if r is not None and (len(r) != 2 or any(isinstance(v, bool) or not isinstance(v, int) or v < 32
                                                 for v in r)):
            raise ValueError(f"ThermalOptics.resolution must be None or (width, height) in pixels, got {r!r}")

    @property
    def extra_blur_sigma_px(self) -> float:
        s = math.sqrt(-math.log(self.lens_mtf_nyquist) / (2.0 * math.pi**2 * 0.25))
        return math.sqrt(max(0.0, s * s - SIM_BLUR_SIGMA_PX**2))


@dataclass(frozen=True)
class RealisticProfile:
    """The realistic profile's sources; None switches one off (:meth:`only` keeps one)."""

    calibration: LabCalibration | None = field(default_factory=LabCalibration)
    pose: PoseSurvey | None = field(default_factory=PoseSurvey)
    skew: TimeSkew | None = field(default_factory=TimeSkew)
    body: HumanBodyModel | None = field(default_factory=HumanBodyModel)
    optics: ThermalOptics | None = field(default_factory=ThermalOptics)

    def __post_init__(self) -> None:
        kinds = {"calibration": LabCalibration, "pose": PoseSurvey, "skew": TimeSkew, "body": HumanBodyModel,
                 "optics": ThermalOptics}
        for name, cls in kinds.items():
            v = getattr(self, name)
            if v is not None and not isinstance(v, cls):
                raise ValueError(f"RealisticProfile.{name} must be a {cls.__name__} or None, got {type(v).__name__}")

    def only(self, *sources: str) -> RealisticProfile:
        """This profile with every source but ``sources`` switched off."""
        bad = [s for s in sources if s not in SOURCES]
        if bad:
            raise ValueError(f"unknown error source {bad[0]!r} (known: {', '.join(SOURCES)})")
        return dataclasses.replace(self, **{s: None for s in SOURCES if s not in sources})

    @property
    def active(self) -> tuple[str, ...]:
        return tuple(s for s in SOURCES if getattr(self, s) is not None)


def parse_sources(text: str) -> tuple[str, ...]:
    """``"calibration,pose"`` to its sources; ``"all"`` every one; refused with the unknown name."""
    parts = tuple(p.strip() for p in text.split(",") if p.strip())
    if parts == ("all",):
        return SOURCES
    bad = [p for p in parts if p not in SOURCES]
    if bad or not parts:
        raise ValueError(f"--sources: unknown error source {bad[0] if bad else text!r} "
                         f"(known: {', '.join(SOURCES)}, or all)")
    return parts


def scenario_profile(scenario) -> str:
    """The scenario's ``[tmf] profile`` ("ideal" without one); a bad table is refused naming the key."""
    table = getattr(scenario, "tmf", None) or {}
    if not isinstance(table, dict):
        raise ValueError(f"tmf: expected a table, got {table!r}")
    for k in table:
        if k != "profile":
            raise ValueError(f"tmf.{k}: unknown key (known: profile)")
    p = table.get("profile", "ideal")
    if p not in PROFILES:
        raise ValueError(f"tmf.profile: unknown profile {p!r} (one of {', '.join(PROFILES)})")
    return p


# -- the world: scenario and simulator ----------------------------------------------------------------------------
def _rng(seed: int, stream: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), 2300 + int(stream)])


def realistic_scenario(scenario, profile: RealisticProfile):
    """The scenario with the optics' resolution (the cameras' width and height; the field of view is kept)."""
    if profile.optics is None or profile.optics.resolution is None:
        return scenario
    w, h = profile.optics.resolution
    robots = tuple(dataclasses.replace(r, cameras={k: dataclasses.replace(c, width=w, height=h) if k in (
        "stereo_ir", "omni_ir") else c for k, c in r.cameras.items()}) for r in scenario.robots)
    return dataclasses.replace(scenario, robots=robots)


def time_skew_s(seed: int, skew: TimeSkew | None) -> float:
    """The O-D robot's frame time minus the stereo pair's, seconds (0 without the source)."""
    if skew is None:
        return 0.0
    rng = _rng(seed, 3)
    return float(rng.uniform(-0.5, 0.5) / skew.frame_rate_hz + rng.normal(0.0, skew.clock_sd_s))


def make_simulator(scenario, profile: RealisticProfile, omni_robot: str = "omni_ir"):
    from sim_fixtures.simulator import Simulator

    skew = time_skew_s(scenario.seed, profile.skew)
    return Simulator(scenario, body_model=profile.body, time_offsets_s={omni_robot: skew} if skew else None)


def surveyed_pose(seed: int, robot_index: int, pose, survey: PoseSurvey | None) -> tuple[float, float, float]:
    """A static robot's surveyed pose: the truth plus one drawn survey error (the truth without the source)."""
    x, y, th = (float(v) for v in pose)
    if survey is None:
        return x, y, th
    e = _rng(seed, 10 + robot_index).normal(0.0, 1.0, 3)
    return (x + survey.xy_sd_m * e[0], y + survey.xy_sd_m * e[1], th + math.radians(survey.yaw_sd_deg) * e[2])


class Degrader:
    """The optics' extra blur and fixed-pattern noise on one camera's images (its pattern drawn once)."""

    def __init__(self, optics: ThermalOptics, shape: tuple[int, int], seed: int, stream: int,
                 ring_mask: np.ndarray | None = None) -> None:
        rng = _rng(seed, 20 + stream)
        h, w = shape
        self.sigma = optics.extra_blur_sigma_px
        sim_netd_grey = 1.5  # the simulator's own temporal noise
        self.extra_netd_grey = math.sqrt(max(0.0, (optics.netd_k * GREY_PER_K) ** 2 - sim_netd_grey**2))
        self.pattern = (rng.normal(0.0, optics.fpn_k * GREY_PER_K, (h, w))
                        + rng.normal(0.0, optics.column_fpn_k * GREY_PER_K, (1, w))).astype(np.float32)
        self.rng = rng
        self.ring_mask = ring_mask

    def __call__(self, img: np.ndarray) -> np.ndarray:
        f = img.astype(np.float32)
        if self.sigma > 0:
            f = cv2.GaussianBlur(f, (0, 0), self.sigma)
        f = f + self.pattern
        if self.extra_netd_grey > 0:
            f = f + self.rng.normal(0.0, self.extra_netd_grey, f.shape).astype(np.float32)
        out = np.clip(np.rint(f), 0, 255).astype(np.uint8)
        if self.ring_mask is not None:
            out[~self.ring_mask] = 0
        return out


# -- the lab calibration -----------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class CalibratedRig:
    """What the estimators believe of the cameras, and how the stereo images are rectified."""

    left: Any  # CameraInfo of the rectified left image
    right: Any
    omni: Any
    baseline_m: float
    maps: tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
    report: dict[str, Any]

    def rectify(self, left: np.ndarray, right: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        (l1, l2), (r1, r2) = self.maps
        return (cv2.remap(left, l1, l2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE),
                cv2.remap(right, r1, r2, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE))


_RIGS: dict[tuple, CalibratedRig] = {}


def _pinhole_truth(info, name: str):
    from sim_fixtures.calibration_views import CameraTruth

    K = np.array([[info.fx, 0.0, info.cx], [0.0, info.fy, info.cy], [0.0, 0.0, 1.0]])
    return CameraTruth(name, "pinhole", info.width, info.height, K, np.zeros(4))


def _omni_truth(info):
    from perception.cameras import camera_from_info
    from sim_fixtures.calibration_views import CameraTruth

    cam = camera_from_info(info)
    K = np.array([[info.fx, 0.0, info.cx], [0.0, info.fy, info.cy], [0.0, 0.0, 1.0]])
    r_in, r_out = (float(cam.radius_of_elevation(math.radians(e))) for e in (-55.0, 25.0))
    return CameraTruth("omni", "omni", info.width, info.height, K, np.zeros(4), float(info.xi), (r_in, r_out))


def lab_calibration(seed: int, cal: LabCalibration, i_left, i_right, i_omni, baseline_m: float) -> CalibratedRig:
    """The project's stereo and omni calibrations on simulated heated-board views of these cameras (cached)."""
    key = (int(seed), cal, i_left, i_right, i_omni, float(baseline_m))
    if key in _RIGS:
        return _RIGS[key]
    from app.calibrate_command import calibrate
    from sim_fixtures.calibration_views import SensorLook, StereoTruth, omni_views, stereo_views

    look = SensorLook(noise_grey=cal.noise_grey, column_noise_grey=cal.column_noise_grey,
                      optics_sigma_px=cal.blur_sigma_px)
    rig = StereoTruth(_pinhole_truth(i_left, "left"), _pinhole_truth(i_right, "right"), np.eye(3),
                      np.array([-baseline_m, 0.0, 0.0]))
    views = stereo_views(cal.views, 50000 + int(seed), rig=rig, look=look, tape_sd_m=cal.tape_sd_m)
    s_out, s_cal = calibrate("stereo", views.as_input(source=f"tmf realistic, seed {seed}"))
    cl, cr, ex = s_cal.camera("left"), s_cal.camera("right"), s_cal.stereo
    size = (i_left.width, i_left.height)
    R1, R2, P1, P2, _, _, _ = cv2.stereoRectify(cl.K, cl.dist, cr.K, cr.dist, size, ex.R, ex.T.reshape(3, 1),
                                                flags=cv2.CALIB_ZERO_DISPARITY, alpha=0)
    maps = (cv2.initUndistortRectifyMap(cl.K, cl.dist, R1, P1, size, cv2.CV_32FC1),
            cv2.initUndistortRectifyMap(cr.K, cr.dist, R2, P2, size, cv2.CV_32FC1))
    # The rectified cameras' x axis is the estimated baseline; the baseline is the bar the pair is mounted on, which
    # the mount fixes in the body, so the rectified left camera keeps the mount's yaw. (The estimate's own frame is
    # turned against the true camera where the principal point and the tangential terms trade off, up to ~1 degree
    # here; the rectification turns it back along with the baseline, which a check against the truth confirms.)
    axis = R1.T @ np.array([0.0, 0.0, 1.0])  # the rectified left camera's optical axis in the estimated camera frame
    turn = math.atan2(float(axis[0]), float(axis[2]))
    left = dataclasses.replace(i_left, fx=float(P1[0, 0]), fy=float(P1[1, 1]), cx=float(P1[0, 2]),
                               cy=float(P1[1, 2]))
    right = dataclasses.replace(i_right, fx=float(P2[0, 0]), fy=float(P2[1, 1]), cx=float(P2[0, 2]),
                                cy=float(P2[1, 2]))
    b_est = float(-P2[0, 3] / P2[0, 0])
    try:
        o_views = omni_views(cal.views, 60000 + int(seed), cam=_omni_truth(i_omni), look=look,
                             tape_sd_m=cal.tape_sd_m)
    except RuntimeError as exc:  # a small ring image shows the thesis's board's squares below ~7 px
        raise ValueError(f"ThermalOptics.resolution: the {i_omni.width}x{i_omni.height} ring camera cannot be "
                         f"calibrated on the thesis's board ({exc}); switch the calibration source off") from None
    o_out, o_cal = calibrate("omni", o_views.as_input(source=f"tmf realistic, seed {seed}"))
    co = o_cal.camera()
    omni = dataclasses.replace(i_omni, fx=float(co.K[0, 0]), fy=float(co.K[1, 1]), cx=float(co.K[0, 2]),
                               cy=float(co.K[1, 2]), xi=float(co.xi))
    report = {
        "stereo_reprojection_px": float(s_out["reprojection_px"]),
        "stereo_rotation_err_deg": float(s_out.get("rotation_err_deg", float("nan"))),
        "baseline_err_mm": (b_est - baseline_m) * 1e3,
        "left_fx_err_px": float(cl.K[0, 0] - i_left.fx),
        "left_cx_err_px": float(cl.K[0, 2] - i_left.cx),
        "rectified_yaw_deg": math.degrees(turn),
        "omni_reprojection_px": float(o_out["reprojection_px"]),
        "omni_cx_err_px": float(co.K[0, 2] - i_omni.cx),
        "omni_cy_err_px": float(co.K[1, 2] - i_omni.cy),
        "omni_xi_err": float(co.xi - i_omni.xi),
    }
    out = CalibratedRig(left, right, omni, b_est, maps, report)
    if len(_RIGS) > 16:
        _RIGS.clear()
    _RIGS[key] = out
    return out
