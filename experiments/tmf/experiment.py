"""Reproduction of the TMF paper's Tables IV, V and VII in simulation (Benli, Spidalieri, Motai).

    target-tracker experiment tmf [--json] [--max-ticks N]      (the command line: :mod:`experiments.tmf.cli`)

Every choice of method below is a field of :class:`TmfSettings` (a frozen dataclass; the defaults are the experiment
as the README's "Multi-robot thermal fusion" section reports it), passed to :func:`run_experiment` and the helpers
that read it: ``dataclasses.replace(TmfSettings(), ring_centre="legs_range")`` runs a variant.

Scenario ``tmf_two_robots``: robot ``stereo_ir`` carries a thermal stereo pair (``ir_left``,
``ir_right``), robot ``omni_ir`` an omnidirectional thermal camera (``omni``). A person stands at
1701, 1300 and 762 mm from the stereo cameras, then stands and walks where a thin pole hides about half of
the person from ``ir_right`` only (``ir_left`` and the ring camera still see the person).

Per tick, with the committed thermal YOLO model (``yolo_onnx``, ``models/thermal_detector.onnx``)
on ``ir_left``, ``ir_right`` and the ring image:

1. **stereo IR**: :func:`perception.stereo_thermal.locate_person` on the ``ir_left`` detection box, with
   ``centre="legs"`` (``TmfSettings.stereo_centre``): the midpoint of the two legs' axes, triangulated from their
   silhouettes (:mod:`perception.stereo_legs`), where the box shows both legs (every static-range tick here; also
   where too few features match for the paper's median, their disparities hinting the legs' range), else the
   paper's median of the matched features; the features' own figure is reported too (``stereo_features``, "paper
   stereo"). The features sit on whichever body part shows corners: a turned person at 0.76 m leaves them all on the far
   leg's edge, 32 mm behind the body's centre;
2. **O-D + perspective fusion**: the O-D ray through the person's centre in the ring-image box and the
   ``ir_left`` ray through the person's centre in its box (``ir_left``: the legs' midpoint from the left image
   alone, :func:`perception.stereo_legs.left_centre_bearing`, wherever the left image shows two legs, stereo fit or
   not: in the occlusion the pole hides a leg from ``ir_right`` only, ``TmfSettings.left_centre``; else the centre
   of the warm, Otsu pixels. Ring image: the midpoint of two legs fitted to it below the horizon,
   :func:`ring_centre` and :mod:`experiments.tmf.omni_legs`, ``TmfSettings.ring_centre``; the middle of the legs'
   azimuths was 0.2-0.3 degrees off, 5-7 mm of O-D fusion error, the ring box's own centre up to ~4 degrees and the warm
   pixels' median azimuth 0.6 degrees; ``centre_method="box"`` restores the plain box centres),
   both by :func:`perception.triangulation.pixel_ray`, intersected by
   :func:`perception.triangulation.triangulate`. The paper's distance is planar, and the
   two box centres are not the same body point (the left box is cut by the image top at close range,
   the ring box centre is some height on the body), so both rays are first projected onto the ground
   plane (direction z set to 0, origin at z = 0): their 2-D intersection is the estimate;
3. **average** of the two positions;
4. **MAP**: :class:`perception.fusion.MapFuser` (``mode="map"``, average prior, ``blend=0``) over the two (with
   ``--od-right``, when ``ir_right`` also detects the person, a third source: the O-D ray with the ``ir_right`` ray;
   off by default, its error is correlated with the O-D fusion's). Each source's own covariance is a first-order
   propagation of its measurement noise (``_stereo_cov``: for the legs, their edges' disparity and column noise; for
   the features, disparity noise and the inlier depths' spread in depth, the feature columns' spread laterally, both
   whole, plus the body-point offset; ``_ray_cov_of``: each ray pixel's person-centre noise on both image axes, plus
   the ring centre's own spread where the farther leg hides), with the noise model's parameters
   (:class:`NoiseModel`) calibrated against the truth on stances the evaluation never uses (``--calibrate``,
   :mod:`experiments.tmf.calibrate`; mean NEES 2 there). MAP then weighs each source's likelihood by its eq. 6
   reliability weight (``TmfSettings.map_reliability``: the covariance divided by the weight) where stereo is the
   features' median (``TmfSettings.legs_reliability``), so a sensor that sees few features of the person now counts
   for less: the paper's MAP "according to the reliability of the sensors". Nothing learnt online scales the
   covariances (``blend=0``, no ``CovarianceScale``): with two sources no learner can tell which one is wrong (see
   ``TmfSettings.map_blend``). Two things made the close-range MAP lose before: the equal split, and the ray covariance
   perturbing only u, which for the ring camera (person left or right of the image centre) is the radial direction, so
   the O-D fusion claimed 6 mm where its error was 20 mm.

   The scenario's thermal cameras integrate light over each pixel column (``column_supersample = 4``), so both
   estimators resolve edges within a pixel: in the scenario as written stereo is 0.07 / 0.37 / 1.18 mm off at
   close / medium / long range and the O-D fusion 0.18 / 5.6 / 1.03 mm (at medium range the farther leg hides
   from the ring camera). MAP beats both at medium and long range (0.21 and 0.56 mm); at close range the two err
   on the same side in depth and MAP (0.09 mm) stays between them: no convex blend of two errors of one sign beats
   the better one.

   One run is one stance: every estimator measures a body point, not the body's centre, so its error is
   mostly a fixed offset that the stance sets, and the signs of two offsets decide whether MAP wins.
   ``--trials N`` (:mod:`experiments.tmf.trials`) draws N stances and compares means over them.

Occlusion (Table V): the reliability weights of :class:`experiments.tmf.reliability.ReliabilityWeights`
(TMF eq. 6) from per-tick feature counts: ``n_stereo = StereoResult.n_inliers`` (0 when stereo gives
nothing) and ``n_od`` = the minimum-eigenvalue features (``cv2.goodFeaturesToTrack``, the same
settings and warm-pixel mask as the stereo module) in the ring-image detection box (0 without one).
The window slides over every tick (15 ticks = 1.5 s), so during the occlusion it holds the occlusion's
own counts. The weighted position multiplies each count weight by the sensor's share in that tick's MAP
fusion and renormalises (the paper: "the MAP estimation will also be proportionally applied to the visual weighted
target position"), the share per direction: the sensor's MAP gain matrix
(:meth:`experiments.tmf.reliability.ReliabilityWeights.weighted_gains`, ``TmfSettings.weighted_gains``; the
paper's MAP is per axis), so stereo counts across its line of sight, not along it, where it ranges worst; the counts
alone (``weighted_eq6``) give stereo 28 % where it ranges 5 times worse than the O-D fusion. In the occlusion the pole
hides one leg from ``ir_right``: stereo ranges the leg it still sees and places the other by its left-image width
(``StereoConfig.legs_one_range``), and the ``ir_left`` ray still goes through the legs' midpoint from the left image
alone. Walking in, the pole can cut the one right edge that ranges a leg; the two legs' radii then disagree
(:data:`perception.stereo_legs.RADIUS_TOLERANCE_PX`) and that leg is placed by its width too.

Geometry: the robots are static, calibrated rigs in the paper, so the simulator's ground-truth
robot poses (``bundle.truth.robot_pose``) place the cameras. The distance is measured on the ground
plane from the ``ir_left`` optical centre (the stereo reference camera; the scenario's 1701 / 1300 / 762
mm are measured from it), truth from ``bundle.truth.actors['target']``.

Profiles (``TmfSettings.profile``, ``--profile``, the scenario's ``[tmf] profile``): ``ideal``, all of the above;
``realistic`` (:mod:`experiments.tmf.realistic`), the error sources the paper names: the estimators get the cameras
from a lab calibration on simulated heated-board views (the stereo images rectified with it), the robots' poses from
a floor survey, the O-D robot's frames a few milliseconds off the stereo pair's, people who are not cylinders
(:class:`sim_fixtures.world.HumanBodyModel`) and the thermal optics' fixed-pattern noise; the truth still scores.

Phases: a static range is a tick where the person stands still (true speed < 0.05 m/s) within +-50 mm
of 762 (close), 1300 (medium) or 1701 mm (long). The occlusion phase is every later tick (after the
last static pause) where the ``ir_left`` or ``ir_right`` truth box shows less than 90 % of the person, or
stereo fails,
while the O-D camera still sees the person (ring truth visible fraction >= 0.3) and at least one of
stereo / O-D fusion gives an estimate.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, replace
from typing import Any

import cv2
import numpy as np

from experiments.tmf import realistic
from experiments.tmf.omni_legs import fit_ring_legs
from experiments.tmf.reliability import ReliabilityWeights
from perception.cameras import camera_from_info, project_world
from perception.detectors.registry import create_detector
from perception.fleet_fusion import flat_ray
from perception.frames import box_pixels
from perception.fusion import MapFuser, SensorAccuracy, SensorEstimate, covariance_intersection, nees
from perception.stereo_legs import centre_bearing, left_centre_bearing
from perception.stereo_thermal import StereoConfig, locate_person
from perception.triangulation import pixel_ray, triangulate

SCENARIO = "tmf_two_robots"  # the scenario as written (TmfSettings.scenario's default)
MODEL_PATH = "models/thermal_detector.onnx"
RANGES = {"close": 762.0, "medium": 1300.0, "long": 1701.0}
RANGE_TOL_MM = 50.0
STATIC_SPEED_MPS = 0.05
OCCLUSION_VISIBLE = 0.9
OD_SEES_VISIBLE = 0.3
MIN_SCORE = 0.5  # detections below this are ignored (the ring image shows the other robot at ~0.3)
STEREO_DISPARITY_SIGMA_PX = 0.5
STEREO_LATERAL_FLOOR_PX = 2.0  # least column noise of the stereo position (the features' column spread adds to it)
RELIABILITY_WINDOW = 15
COV_FLOOR_M2 = 1e-10  # keeps the covariances invertible (0.01 mm: the errors here are 0.1-1 mm, not more)
MIN_RELIABILITY = 1e-3  # a weight of 0 would make the covariance infinite


@dataclass(frozen=True)
class NoiseModel:
    """The estimators' noise models. Calibrated once against the simulator's truth, on stances that the evaluation
    never uses (``experiment tmf --calibrate``: trials 1000-1015), as a lab would with motion capture; the fusion
    itself never sees the truth.

    ``ray_sigma_px``: the person-centre noise of the perspective (``ir_left``) ray's pixel, on each image axis.
    ``ring_sigma_px``: the same for the ring image's pixel (its bearing runs along the circle; where the farther leg
    hides, :func:`ring_centre`'s own spread adds to it).
    ``stereo_body_depth_m`` / ``stereo_body_lateral_m``: the spread of the offset between the stereo features'
    median and the body's centre, along and across the line of sight (see :func:`_stereo_cov`).
    ``legs_disparity_px`` / ``legs_column_px``: the legs' midpoint's disparity and column noise (the silhouette edges'
    sub-pixel error: thresholding, rendering), which eq. 3 turns into ``z^2 / (f B)`` and ``z / f`` metres.
    ``legs_width_px``: the sd of a leg's left-image width; the ratio of the two legs' widths (at one radius, their
    ranges' ratio) places a leg the right camera does not see (``StereoConfig.legs_one_range``).
    """

    ray_sigma_px: float = 0.0657
    ring_sigma_px: float = 0.0641
    stereo_body_depth_m: float = 0.0075
    stereo_body_lateral_m: float = 0.0240
    legs_disparity_px: float = 0.0528
    legs_column_px: float = 0.0456
    legs_width_px: float = 0.0961

    def __post_init__(self) -> None:
        for name in ("ray_sigma_px", "ring_sigma_px", "stereo_body_depth_m", "stereo_body_lateral_m",
                     "legs_disparity_px", "legs_column_px", "legs_width_px"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise ValueError(f"NoiseModel.{name} must be a finite number >= 0, got {v!r}")
        for name in ("ray_sigma_px", "ring_sigma_px"):
            if getattr(self, name) <= 0:
                raise ValueError(f"NoiseModel.{name} must be > 0, got {getattr(self, name)}")


CHOICES = {
    "centre_method": ("warm", "box"),
    "ring_centre": ("cylinders", "legs_range"),
    "left_centre": ("legs", "warm"),
    "stereo_centre": ("legs", "features"),
}


@dataclass(frozen=True)
class TmfSettings:
    """The experiment's choices of method, passed to :func:`run_experiment` (and to the trials and the calibration,
    which run it); the defaults are the experiment that the README reports. ``dataclasses.replace(TmfSettings(),
    ...)`` gives a variant.

    ``scenario``: the scenario file's name (``tmf_two_robots``); :func:`run_experiment` also takes a loaded one.

    ``centre_method``: ``"warm"``, the person's centre in a detection box is its heat signature's (warm, Otsu
    pixels; in the ring image see ``ring_centre``); ``"box"``, the box centre.

    ``ring_centre``: the ring image's centre, ``"cylinders"``, the midpoint of two vertical cylinders fitted to the
    legs below the horizon (:func:`experiments.tmf.omni_legs.fit_ring_legs`); ``"legs_range"``, the middle of the
    legs' azimuth range (0.2-0.3 degrees off: the nearer leg subtends more angle).

    ``left_centre``: the ``ir_left`` ray, ``"legs"``, through the legs' midpoint from the left image alone wherever
    it shows two legs, stereo fit or not (:func:`perception.stereo_legs.left_centre_bearing`; in the occlusion the
    pole hides a leg from ``ir_right`` only); ``"warm"``, through the warm pixels' centre.

    ``stereo_centre``: stereo places the person at ``"legs"``, the midpoint of the legs' axes triangulated from
    their silhouettes (:mod:`perception.stereo_legs`), falling back to the paper's median of the matched features
    where the box does not show two legs; ``"features"``, the paper's stereo alone. The features' figure is reported
    beside either way (``stereo_features``).

    ``use_od_right`` (``--od-right``): MAP also fuses the O-D ray x ``ir_right`` ray when ``ir_right`` detects the
    person. Off: it shares the O-D ray with the O-D fusion, so its error is correlated with it, while MapFuser
    assumes independent sensors. ``od_pair_ci``: with it, the two O-D triangulations are first merged by covariance
    intersection (consistent for any correlation), then MAP-fused with stereo. Its ``ir_right`` ray goes through the
    warm pixels' centre (only ``ir_left``'s through the legs' midpoint), so the full run with it gives MAP close 4.5,
    medium 3.2, long 0.98 mm (without: 0.09 / 0.21 / 0.56).

    ``map_blend``: MapFuser's blend, 0, and no CovarianceScale: with two sources, neither learner can tell which one
    is wrong. The residual-learnt variances (SensorAccuracy) see only the sum of the two and drift to an equal split
    (blend 0.5 gave 13.6 mm at close range, where stereo alone is 2.9 mm); CovarianceScale, fitting per-source scales
    to the one disagreement vector, blames whichever claims more variance along it (a turned person, stereo 100 mm
    long: it scaled the O-D fusion's depth variance by 12 and stereo's by 0.4, MAP 58 mm where the O-D fusion was 3
    mm). Each source's own covariance, from a calibrated noise model (``noise``), and its eq. 6 reliability decide.

    ``map_reliability``: MAP weighs each source's likelihood by its eq. 6 reliability weight (its covariance divided
    by the weight): a sensor that sees few features of the person now (stereo with 5 features on a turned person's
    torso corners, or under occlusion) counts for less than its covariance alone says. ``legs_reliability``: the eq.
    6 weights count features, so they power the likelihoods only where stereo is the features' median; the legs'
    midpoint does not rest on them (at 0.76 m a person shows the stereo pair five corners or fewer, and their weight
    made MAP follow the O-D fusion, four times worse there). True powers the legs' stereo too.

    ``weighted_gains``: the weighted position multiplies each sensor's eq. 6 count weight by its MAP share per
    direction (its gain matrix, :meth:`experiments.tmf.reliability.ReliabilityWeights.weighted_gains`; the paper's
    MAP is per axis), not by half the gain's trace: a scalar share gave stereo in the occlusion as much say along its
    line of sight, where one pixel of disparity is 40 mm at 2.9 m, as across it. False: the scalar shares.

    ``noise``: the estimators' noise models (:class:`NoiseModel`, calibrated by ``--calibrate``).

    ``profile``: ``"ideal"``, the simulator's exact cameras, true poses, one instant, cylinder legs; ``"realistic"``,
    the error sources of ``realistic`` (:class:`experiments.tmf.realistic.RealisticProfile`: the lab's calibration,
    surveyed poses, time skew, a body that is not cylinders, the thermal optics; ``.only(...)`` keeps some).
    :func:`profile_settings` gives either with its calibrated noise model.

    ``pause_s``: how long the person stands at each waypoint and before setting off, in seconds (None: the
    scenario's own, 5 s in ``tmf_two_robots``); the run is shortened by the time saved (:func:`with_pauses`). The
    tests run the scenario with 1 s pauses: the same stances and walk, a fifth of the static ticks.
    """

    scenario: str = SCENARIO
    centre_method: str = "warm"
    ring_centre: str = "cylinders"
    left_centre: str = "legs"
    stereo_centre: str = "legs"
    use_od_right: bool = False
    od_pair_ci: bool = True
    map_blend: float = 0.0
    map_reliability: bool = True
    legs_reliability: bool = False
    weighted_gains: bool = True
    noise: NoiseModel = NoiseModel()
    pause_s: float | None = None
    profile: str = "ideal"
    realistic: realistic.RealisticProfile = realistic.RealisticProfile()

    def __post_init__(self) -> None:
        if not isinstance(self.scenario, str) or not self.scenario:
            raise ValueError(f"TmfSettings.scenario must be a scenario name, got {self.scenario!r}")
        for name, allowed in CHOICES.items():
            if getattr(self, name) not in allowed:
                raise ValueError(f"TmfSettings.{name} must be one of {', '.join(map(repr, allowed))}, "
                                 f"got {getattr(self, name)!r}")
        for name in ("use_od_right", "od_pair_ci", "map_reliability", "legs_reliability", "weighted_gains"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"TmfSettings.{name} must be True or False, got {getattr(self, name)!r}")
        b = self.map_blend
        if isinstance(b, bool) or not isinstance(b, (int, float)) or not 0.0 <= b <= 1.0:
            raise ValueError(f"TmfSettings.map_blend must be a number in [0, 1], got {b!r}")
        if not isinstance(self.noise, NoiseModel):
            raise ValueError(f"TmfSettings.noise must be a NoiseModel, got {type(self.noise).__name__}")
        if self.profile not in realistic.PROFILES:
            raise ValueError(f"TmfSettings.profile must be one of {', '.join(map(repr, realistic.PROFILES))}, "
                             f"got {self.profile!r}")
        if not isinstance(self.realistic, realistic.RealisticProfile):
            raise ValueError(f"TmfSettings.realistic must be a RealisticProfile, got {type(self.realistic).__name__}")
        p = self.pause_s
        if p is not None and (isinstance(p, bool) or not isinstance(p, (int, float)) or not 0.0 < p < math.inf):
            raise ValueError(f"TmfSettings.pause_s must be None or a number of seconds > 0, got {p!r}")


DEFAULT_SETTINGS = TmfSettings()
# The realistic profile's noise model: the same calibration as NoiseModel's (trials 1000-1015, never the
# evaluation's, static ranges) with every realistic source on and 1 s pauses (``python -m experiments.tmf.checks
# realistic-calibration``, 7 min on one core): mean NEES 2.00 / 2.00 / 2.02 (features, legs, O-D fusion) there. The
# pixel terms now carry what the realistic sources add in pixels: the ir_left ray's centre is 25-72 px off the
# body's centre (the warm pixels' centre or the legs' midpoint of a person with a bag, arms and a coat), the ring's
# 2.7-3.2 px (the survey's 0.32 degrees of heading alone is 1.1 px at the person's ring radius).
REALISTIC_NOISE = NoiseModel(
    ray_sigma_px=48.669,
    ring_sigma_px=2.862,
    stereo_body_depth_m=0.0217,
    stereo_body_lateral_m=0.0576,
    legs_disparity_px=2.280,
    legs_column_px=6.950,
    legs_width_px=0.145,
)


def profile_settings(profile: str = "ideal", sources: tuple[str, ...] | None = None,
                     base: TmfSettings = DEFAULT_SETTINGS) -> TmfSettings:
    """``base`` in ``profile`` with that profile's noise model; ``sources``: the realistic sources kept (all)."""
    if profile not in realistic.PROFILES:
        raise ValueError(f"profile: unknown profile {profile!r} (one of {', '.join(realistic.PROFILES)})")
    if profile == "ideal":
        if sources is not None:
            raise ValueError("--sources needs --profile realistic")
        return replace(base, profile="ideal")
    prof = base.realistic if sources is None else base.realistic.only(*sources)
    return replace(base, profile="realistic", realistic=prof, noise=REALISTIC_NOISE)


def with_pauses(scenario, pause_s: float | None):
    """``scenario`` with its target standing ``pause_s`` seconds at each waypoint and before it sets off, and the
    run shortened by the time that saves (so that it still ends as long after the last waypoint; a looping target's
    run keeps its length); ``None``: as it is. Pauses no longer than the scenario's own only."""
    if pause_s is None or scenario.target is None:
        return scenario
    t = scenario.target
    if pause_s > t.pause_s or pause_s > t.start_delay_s:
        raise ValueError(f"pause_s {pause_s} s is longer than the scenario's own pauses ({t.pause_s} s, start "
                         f"delay {t.start_delay_s} s)")
    saved = (t.start_delay_s - pause_s) + (t.pause_s - pause_s) * (len(t.waypoints_m) - 1)
    target = replace(t, pause_s=float(pause_s), start_delay_s=float(pause_s))
    return replace(scenario, target=target, duration_s=scenario.duration_s - (0.0 if t.loop else saved))


# Paper numbers, copied from the text of 000_47c1b75c9cf496a4.txt.
PAPER: dict[str, Any] = {
    "table_iv": {  # O-D IR and Stereo IR multisensor fusion; average error (mm)
        "long": {"distance_mm": 1701, "stereo_mm": 75.89, "od_fusion_mm": 59.70, "estimation_error_pct": 3.98},
        "medium": {"distance_mm": 1300, "stereo_mm": 84.19, "od_fusion_mm": 78.30, "estimation_error_pct": 6.24},
        "close": {"distance_mm": 762, "stereo_mm": 79.00, "od_fusion_mm": 96.25, "estimation_error_pct": 11.49},
        "average": {"distance_mm": None, "stereo_mm": 79.69, "od_fusion_mm": 78.08, "estimation_error_pct": 7.23},
        "note": "the 'Avg. Error' row prints 0.00 in the distance column (garbled; Table VI gives 1254 mm)",
    },
    "table_v": {  # retrieval of occluded trajectory
        "stereo": {"error_mm": 61.42, "avg_features": 10, "retrieved_pct": 2.04},
        "od_fusion": {"error_mm": 42.42, "avg_features": 15, "retrieved_pct": 1.41},
        "weighted": {"error_mm": 42.35, "avg_features": 25, "retrieved_pct": 1.41},
        "note": "the text calls 42.35 mm the O-D IR error and the table gives it to the weighted position "
        "(O-D 42.42 mm): one of the two is garbled; the table's values are used",
    },
    "table_vii": {  # localization by TMF with MAP estimation (mm; last column %)
        "stereo": {"close_mm": 79.0071, "long_mm": 75.8986, "prediction_error_mm": 80.0783, "long_pct": 4.46},
        "od_fusion": {"close_mm": 96.2575, "long_mm": 59.7014, "prediction_error_mm": 83.5565, "long_pct": 3.51},
        "average": {"close_mm": 79.7874, "long_mm": 51.7935, "prediction_error_mm": 73.8225, "long_pct": 3.04},
        "map": {"close_mm": 80.3720, "long_mm": 48.3027, "prediction_error_mm": 67.5892, "long_pct": 2.83},
        "note": "Table VII has no medium-range column; its 'Prediction Error' column (overall) does not match "
        "Table IV's averages (stereo 80.08 vs 79.69 mm)",
    },
}


# -- geometry helpers --------------------------------------------------------------------------------------------
def _world_of_body(pose, p_body) -> np.ndarray:
    x, y, th = (float(v) for v in pose)
    c, s = math.cos(th), math.sin(th)
    return np.array([x + c * p_body[0] - s * p_body[1], y + s * p_body[0] + c * p_body[1]])


def _centre(box) -> tuple[float, float]:
    x, y, w, h = box
    return x + w / 2.0, y + h / 2.0


def _otsu_in_box(image, box) -> tuple[np.ndarray, int, int] | None:
    """The warm (Otsu) mask of the part of ``box`` inside the image, with its top-left pixel; None when that
    part is under 3 pixels wide or high."""
    x0, y0, x1, y1 = box_pixels(box, image.shape[1], image.shape[0])
    if x1 - x0 < 3 or y1 - y0 < 3:
        return None
    _, hot = cv2.threshold(image[y0:y1, x0:x1], 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    return hot, x0, y0


def _warm_pixels(image, box) -> tuple[np.ndarray, np.ndarray] | None:
    """Pixel coordinates of the warm (Otsu) pixels inside ``box``; None when the box is empty."""
    warm = _otsu_in_box(image, box)
    if warm is None:
        return None
    hot, x0, y0 = warm
    ys, xs = np.nonzero(hot)
    if len(xs) == 0:
        return None
    return xs.astype(float) + x0, ys.astype(float) + y0


def person_centre(image, box, info, settings: TmfSettings = DEFAULT_SETTINGS) -> tuple[float, float]:
    """The person's centre inside a detection box: its heat signature's centre, the box centre as a fallback
    (``settings.centre_method``).

    Perspective image: the centroid of the warm pixels. Ring (omni) image: see :func:`_ring_centre`.
    """
    if info.model == "omni":
        return ring_centre(image, box, info, settings)[:2]
    return _perspective_centre(image, box, settings)


def ring_centre(image, box, info, settings: TmfSettings = DEFAULT_SETTINGS) -> tuple[float, float, float]:
    """:func:`person_centre` in the ring image, with the extra bearing spread (radians) of its centre: where the
    farther leg hides behind the nearer one (:attr:`experiments.tmf.omni_legs.RingLegsFit.centre_sd_rad`), else 0."""
    if settings.centre_method == "box":
        return (*_centre(box), 0.0)
    c = _ring_centre(image, box, info, settings)
    return (*_centre(box), 0.0) if c is None else c


def _perspective_centre(image, box, settings: TmfSettings = DEFAULT_SETTINGS) -> tuple[float, float]:
    if settings.centre_method == "box":
        return _centre(box)
    px = _warm_pixels(image, box)
    if px is None:
        return _centre(box)
    xs, ys = px
    return float(xs.mean()), float(ys.mean())


def _ring_centre(image, box, info, settings: TmfSettings = DEFAULT_SETTINGS) -> tuple[float, float, float] | None:
    """The bearing of a person's vertical axis in the ring image: the legs' midpoint (x, y and its own spread).

    The axis-aligned box's centre is off the person's azimuth (the person is a radial wedge: up to ~4 degrees
    here), and so, less, is the warm pixels' median azimuth: it is the angular middle of the silhouette, and a
    body seen in perspective is not centred in it. The nearer end of a body that is deep along the line of
    sight subtends more angle than the farther end, which moves the silhouette's middle by about
    ``-w d / D^2`` (``w``, ``d``: half-width across and half-depth along the ray of the body's footprint,
    ``D`` its range): for the torso, 0.22 x 0.38 m, seen from 1.5 m at 18 degrees off its long axis, 0.6 degrees
    (15 mm across, and the same again in the O-D fusion's distance). The legs' footprint is smaller, so their
    silhouette's middle is off by less (0.2-0.3 degrees). They are found as what hangs from the torso: the warm
    pixels below the camera's horizon (a level ray: below the camera's height) reached from the horizon inwards
    without a break, per azimuth within the azimuth range of the warm part above the horizon; the azimuths whose
    unbroken run is at least half the longest are the legs. That leaves out warm things below or beside the
    person (a robot's wheels, a radiator) that the Otsu mask joins to the legs. With ``settings.ring_centre ==
    "cylinders"`` (the default) two vertical cylinders are then fitted to the ring image over that azimuth range
    (:func:`experiments.tmf.omni_legs.fit_ring_legs`: the feet's depressions give each leg's range, so the nearer leg's
    larger angle no longer biases the middle) and the bearing is their axes' midpoint; ``"legs_range"`` keeps the
    middle of the range. The third value returned is the fit's own bearing spread where the farther leg hides.
    Falls back to the warm pixels' median azimuth when there is no part above or below the horizon. The radius
    is the warm pixels' median radius, as before (the planar experiment uses only the azimuth).
    """
    warm = _otsu_in_box(image, box)
    if warm is None:
        return None
    hot, x0, y0 = warm
    h, w = image.shape[:2]
    n, labels, stats, _ = cv2.connectedComponentsWithStats(hot, connectivity=8)
    if n < 2:
        return None
    mask = np.zeros((h, w), np.uint8)  # the largest warm component: the person, not the other warm things
    mask[y0:y0 + hot.shape[0], x0:x0 + hot.shape[1]][labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))] = 255
    ys, xs = np.nonzero(mask)
    dx, dy = xs - info.cx, ys - info.cy
    rad = np.hypot(dx, dy)
    r_med = float(np.median(rad))
    ref = math.atan2(float(dy.mean()), float(dx.mean()))
    rel = np.angle(np.exp(1j * (np.arctan2(dy, dx) - ref)))  # azimuths about ref, no wrap-around
    azimuth = ref + float(np.median(rel))  # the fallback
    spread = 0.0
    # the horizon: the image radius of a level ray (the omni optical z axis is the vertical mirror axis)
    uv, _ = camera_from_info(info).project(np.array([[1.0, 0.0, 0.0]]))
    r_h = float(np.hypot(uv[0, 0] - info.cx, uv[0, 1] - info.cy))
    up = rad >= r_h
    if up.sum() >= 10 and (~up).sum() >= 10:
        lo, hi = np.percentile(rel[up], 1.0), np.percentile(rel[up], 99.0)
        step = 0.25 / r_h  # a quarter pixel of arc at the horizon
        az = ref + np.arange(lo, hi + step, step)
        radii = r_h - 0.5 - np.arange(int(r_h - rad.min()) + 1)  # one-pixel steps inwards from the horizon
        mx = (info.cx + radii[None, :] * np.cos(az)[:, None]).astype(np.float32)
        my = (info.cy + radii[None, :] * np.sin(az)[:, None]).astype(np.float32)
        polar = cv2.remap(mask, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0) > 127
        polar = cv2.morphologyEx(polar.astype(np.uint8), cv2.MORPH_CLOSE, np.ones((1, 3), np.uint8))
        run = np.cumprod(polar, axis=1).sum(axis=1)  # warm samples from the horizon inwards without a break
        if run.max() >= 3:
            legs = az[run >= 0.5 * run.max()]
            azimuth = 0.5 * (float(legs.min()) + float(legs.max()))
            if settings.ring_centre == "cylinders":
                fit = fit_ring_legs(image, info, (float(legs.min()), float(legs.max())))
                if fit is not None:
                    azimuth, spread = fit.centre_azimuth_rad, fit.centre_sd_rad
    return info.cx + r_med * math.cos(azimuth), info.cy + r_med * math.sin(azimuth), spread


def _intersect(u1, v1, info1, pose1, u2, v2, info2, pose2) -> np.ndarray | None:
    try:
        r1 = flat_ray(pixel_ray(u1, v1, info1, pose1))
        r2 = flat_ray(pixel_ray(u2, v2, info2, pose2))
    except ValueError:
        return None
    if r1 is None or r2 is None:
        return None
    tri = triangulate(r1, r2, max_gap_m=0.05)
    return None if not tri.valid else np.asarray(tri.point[:2], float)


def _ray_jacobians(u1, v1, info1, pose1, u2, v2, info2, pose2, xy,
                   bearing_sd1_rad: float = 0.0) -> tuple[np.ndarray, np.ndarray] | None:
    """The planar intersection's first-order response (2, 4) to one pixel on u and on v of both pixels, and (2,) to
    ``bearing_sd1_rad`` of bearing spread of the first (ring) pixel, along the circle about the image centre.

    Both axes matter: in the ring image the bearing runs along the circle, which is v where the person is left
    or right of the image centre (u there only changes the elevation, which the ground-plane projection drops).
    """
    steps = [(1.0, 0.0, 0.0, 0.0), (0.0, 1.0, 0.0, 0.0), (0.0, 0.0, 1.0, 0.0), (0.0, 0.0, 0.0, 1.0)]
    dx, dy = u1 - info1.cx, v1 - info1.cy
    r = math.hypot(dx, dy)
    spread = bearing_sd1_rad > 0 and r > 0
    if spread:  # one pixel along the circle; the response is scaled to the spread in pixels there
        steps.append((-dy / r, dx / r, 0.0, 0.0))
    cols = []
    for du1, dv1, du2, dv2 in steps:
        p = _intersect(u1 + du1, v1 + dv1, info1, pose1, u2 + du2, v2 + dv2, info2, pose2)
        if p is None:
            return None
        cols.append(p - xy)
    j = np.stack(cols[:4], axis=1)
    return j, (cols[4] * bearing_sd1_rad * r if spread else np.zeros(2))


def _ray_cov_parts(j: np.ndarray, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The covariance's parts: the ring pixel's and the other pixel's at 1 px, and the ring centre's spread."""
    return j[:, :2] @ j[:, :2].T, j[:, 2:] @ j[:, 2:].T, np.outer(s, s)


def _ray_cov_of(ring_cov: np.ndarray, other_cov: np.ndarray, spread_cov: np.ndarray, sigma1_px: float,
                sigma2_px: float) -> np.ndarray:
    return ring_cov * sigma1_px**2 + other_cov * sigma2_px**2 + spread_cov + np.eye(2) * COV_FLOOR_M2


def _pixel_of(xy, pose, info) -> np.ndarray:
    """The pixel of a floor point's vertical line (at half a metre up) in a level camera: truth, for calibration."""
    uv, _ = project_world(np.array([[float(xy[0]), float(xy[1]), 0.5]]), pose, info)
    return uv[0]


def _one_range_sd(legs, width_px: float) -> float:
    """The legs' midpoint's extra depth sd (metres) where the right image ranged one leg only: the hidden leg's range
    is the ranged one's times the ratio of their left-image widths, each known to ``width_px``, and the midpoint
    moves by half of its error. The widths' errors are not the edges' noise (hundredths of a pixel) but their
    biases, a tenth of a pixel or more that differs between the legs (texture, what is behind each edge)."""
    if all(legs.ranged):
        return 0.0
    hidden = 0 if not legs.ranged[0] else 1
    ratio_sd = width_px * float(np.sqrt(np.sum(1.0 / np.square(np.asarray(legs.widths_px, float)))))
    return 0.5 * float(np.hypot(*legs.axes_xz[hidden])) * ratio_sd


def _stereo_parts(res, info, baseline_m: float, method: str | None = None,
                  noise: NoiseModel | None = None) -> tuple[float, float]:
    """(depth sd, lateral sd) in metres of the stereo point's own measured noise. ``method`` ("features" or "legs",
    default ``res.centre_method``): the features' disparity noise and the inliers' spreads, or the legs' edges'
    spread over the rows (the standard error of their medians), with :func:`_one_range_sd` where the right image
    ranged one leg only (``noise``: its width noise, default :class:`NoiseModel`'s)."""
    method = res.centre_method if method is None else method
    if method == "legs":
        z = float(res.legs.centre_xz[1])
        se_px = 1.2533 * res.legs.edge_sd_px / math.sqrt(res.legs.n_rows)
        one = _one_range_sd(res.legs, (NoiseModel() if noise is None else noise).legs_width_px)
        los = math.cos(_stereo_bearing(res, method))  # a disparity error moves the point along its line of sight
        return math.hypot(z * z / (info.fx * baseline_m) * math.sqrt(2.0) * se_px / los, one), z / info.fx * se_px
    z = float(res.features_point_cam[2]) if res.features_point_cam is not None else float(res.depth_m)
    s_depth = math.hypot(z * z / (info.fx * baseline_m) * STEREO_DISPARITY_SIGMA_PX, res.depth_spread_m or 0.0)
    cols = np.asarray(res.points_left, float).reshape(-1, 2)[np.asarray(res.inliers, bool), 0]
    spread_px = 0.0
    if len(cols):
        spread_px = 1.2533 * 1.4826 * float(np.median(np.abs(cols - np.median(cols))))
    return s_depth / math.cos(_stereo_bearing(res, method)), z / info.fx * math.hypot(STEREO_LATERAL_FLOOR_PX,
                                                                                    spread_px)


def _stereo_bearing(res, method: str) -> float:
    """The bearing (radians, ``atan2(x, z)``, x right) of the stereo point of ``method`` in the left optical frame:
    its covariance's depth axis is its line of sight, not the optical axis (the person is up to 16 degrees off it
    here)."""
    p = res.point_cam if method == res.centre_method else res.features_point_cam
    return math.atan2(float(p[0]), float(p[2]))


def _stereo_model_scale(res, info, baseline_m: float, method: str | None = None) -> tuple[float, float]:
    """Metres per unit of the noise model's stereo terms, along and across the line of sight: 1 for the features'
    body offset (in metres), ``z^2 / (f B)`` and ``z / f`` for the legs' disparity and column noise (in pixels)."""
    method = res.centre_method if method is None else method
    if method == "legs":
        z = float(res.legs.centre_xz[1])
        return z * z / (info.fx * baseline_m) / math.cos(_stereo_bearing(res, method)), z / info.fx
    return 1.0, 1.0


def _stereo_terms(noise: NoiseModel, method: str) -> tuple[float, float]:
    if method == "legs":
        return noise.legs_disparity_px, noise.legs_column_px
    return noise.stereo_body_depth_m, noise.stereo_body_lateral_m


def _view_rotation(pose, info, bearing: float = 0.0) -> np.ndarray:
    """World from the ground-plane (depth, lateral) axes of the camera's line of sight at ``bearing`` (radians,
    x right of the optical axis; 0: the optical axis)."""
    th = float(pose[2]) + float(info.yaw_rad) - float(bearing)
    return np.array([[math.cos(th), -math.sin(th)], [math.sin(th), math.cos(th)]])


def _stereo_cov(parts: tuple[float, float], model_sd: tuple[float, float], info, pose,
                bearing: float = 0.0) -> np.ndarray:
    """The stereo point's own noise (:func:`_stereo_parts`) plus the noise model's term (``model_sd``, metres:
    :func:`_stereo_terms` times :func:`_stereo_model_scale`), along and across its line of sight (``bearing``).

    Features: their spreads enter whole, not as standard errors (spread / sqrt(n)): the features are not independent
    draws around the person's axis but sit on a few body parts (the hip line or one leg's edges at close range, one
    arm, the back of a turned torso), so their median is off the axis by up to their spread whatever their number
    (with the standard errors stereo claimed 5-20 times too little, NEES 10-19). Even whole, the spreads miss the
    offset of the body part itself: a turned person's features can all sit on one leg, or on the far corners of the
    torso's underside, 100 mm behind the body's centre with a spread of 10 mm; the body offset is that offset's
    spread over stances. Legs: the midpoint of the legs' axes is the body's centre; what is left is the edges'
    sub-pixel error, in disparity and column. Both terms are calibrated against the simulator's truth
    (``--calibrate``).
    """
    s_depth = math.hypot(parts[0], model_sd[0])
    s_lat = math.hypot(parts[1], model_sd[1])
    r = _view_rotation(pose, info, bearing)
    return r @ np.diag([s_depth**2 + COV_FLOOR_M2, s_lat**2 + COV_FLOOR_M2]) @ r.T


def _best(dets) -> Any:
    good = [d for d in dets if d.score >= MIN_SCORE and d.label in ("person", "human", "target")] or [
        d for d in dets if d.score >= MIN_SCORE
    ]
    return max(good, key=lambda d: d.score) if good else None


def _od_features(image, box, cfg: StereoConfig) -> int:
    warm = _otsu_in_box(image, box)
    if warm is None:
        return 0
    hot, x0, y0 = warm
    mask = np.zeros(image.shape[:2], np.uint8)
    k = 2 * cfg.warm_dilate_px + 1
    mask[y0:y0 + hot.shape[0], x0:x0 + hot.shape[1]] = cv2.dilate(hot, np.ones((k, k), np.uint8))
    c = cv2.goodFeaturesToTrack(
        image,
        maxCorners=cfg.max_features,
        qualityLevel=cfg.quality_level,
        minDistance=cfg.min_distance_px,
        mask=mask,
        blockSize=cfg.feature_block,
        useHarrisDetector=False,
    )
    return 0 if c is None else int(len(c))


def _truth_vis(truth, cam: str) -> float:
    for b in truth.boxes.get(cam, []):
        if b.actor == "target":
            return float(b.visible_fraction) if b.box is not None else 0.0
    return 0.0


def _mean(xs) -> float | None:
    xs = [x for x in xs if x is not None]
    return float(np.mean(xs)) if xs else None


# -- the experiment ----------------------------------------------------------------------------------------------
def run_experiment(
    max_ticks: int | None = None,
    progress: bool = True,
    scenario=None,
    settings: TmfSettings = DEFAULT_SETTINGS,
    keep_rows: bool = False,
) -> dict:
    """One run of ``scenario`` (a loaded scenario; default: ``settings.scenario`` as written, ``tmf_two_robots``);
    :mod:`experiments.tmf.trials` runs it over drawn stances. ``settings``: the choices of method and the noise
    model (:class:`TmfSettings`); ``keep_rows``: the result also holds every tick's row (``rows``), with the
    calibration data (``cal``)."""
    if not isinstance(settings, TmfSettings):
        raise TypeError(f"settings must be a TmfSettings, got {type(settings).__name__}")
    noise = settings.noise
    from sim_fixtures.scenario import load_scenario
    from sim_fixtures.simulator import Simulator

    scenario = with_pauses(load_scenario(settings.scenario) if scenario is None else scenario, settings.pause_s)
    prof = settings.realistic if settings.profile == "realistic" else None
    if prof is None:
        sim = Simulator(scenario)
    else:
        scenario = realistic.realistic_scenario(scenario, prof)
        sim = realistic.make_simulator(scenario, prof)
    infos = sim.camera_infos()
    i_left, i_right = infos["stereo_ir"]["ir_left"], infos["stereo_ir"]["ir_right"]
    i_omni = infos["omni_ir"]["omni"]
    true_mount = i_left.mount_m  # scoring: the distance from the true left optical centre
    baseline = float(np.linalg.norm(np.subtract(i_left.mount_m, i_right.mount_m)))
    rig = degrade = None
    profile_report: dict[str, Any] = {}
    if prof is not None:
        profile_report = {"sources": list(prof.active), "time_skew_ms": 1e3 * realistic.time_skew_s(
            scenario.seed, prof.skew)}
        if prof.optics is not None:
            ring_mask = sim.robots["omni_ir"].cameras[0].inside
            degrade = {name: realistic.Degrader(prof.optics, (info.height, info.width), scenario.seed, k,
                                                ring_mask if name == "omni" else None)
                       for k, (name, info) in enumerate((("ir_left", i_left), ("ir_right", i_right),
                                                         ("omni", i_omni)))}
            profile_report["extra_blur_sigma_px"] = prof.optics.extra_blur_sigma_px
        if prof.calibration is not None:  # the estimators get the lab's calibration, the images its rectification
            rig = realistic.lab_calibration(scenario.seed, prof.calibration, i_left, i_right, i_omni, baseline)
            i_left, i_right, i_omni, baseline = rig.left, rig.right, rig.omni, rig.baseline_m
            profile_report["calibration"] = rig.report
    det = create_detector("yolo_onnx", model_path=MODEL_PATH, threads=1)
    cfg = StereoConfig(centre=settings.stereo_centre)
    fuser = MapFuser(
        mode="map",
        prior="average",
        accuracy=SensorAccuracy(alpha=0.05, initial=0.01, floor=1e-6),
        blend=settings.map_blend,
    )
    rel = ReliabilityWeights(window=RELIABILITY_WINDOW)

    n_ticks = scenario.n_ticks if max_ticks is None else min(int(max_ticks), scenario.n_ticks)
    rows: list[dict] = []
    last_static_tick = -1
    t0 = time.perf_counter()
    bundles = sim.reset()
    for k in range(n_ticks):
        if k:
            bundles = sim.step()
        bs, bo = bundles["stereo_ir"], bundles["omni_ir"]
        pose_s, pose_o = bs.truth.robot_pose, bo.truth.robot_pose
        tgt = bs.truth.actors["target"]
        cam_xy = _world_of_body(pose_s, true_mount)
        true_xy = np.array([tgt.x, tgt.y])
        true_d = float(np.linalg.norm(true_xy - cam_xy))
        images = {"ir_left": bs.images["ir_left"], "ir_right": bs.images["ir_right"], "omni": bo.images["omni"]}
        if prof is not None:  # what the robots believe: surveyed poses, degraded and rectified images
            pose_s = realistic.surveyed_pose(scenario.seed, 0, pose_s, prof.pose)
            pose_o = realistic.surveyed_pose(scenario.seed, 1, pose_o, prof.pose)
            if degrade is not None:
                images = {name: degrade[name](img) for name, img in images.items()}
            if rig is not None:
                images["ir_left"], images["ir_right"] = rig.rectify(images["ir_left"], images["ir_right"])

        d_left = _best(det.detect(images["ir_left"]))
        d_right = _best(det.detect(images["ir_right"]))
        d_omni = _best(det.detect(images["omni"]))

        est: dict[str, np.ndarray] = {}
        covs: dict[str, np.ndarray] = {}
        n_stereo = 0
        row_cal: dict[str, Any] = {}
        map_gains: dict[str, np.ndarray] = {}
        stereo_ok = False
        left_legs = None
        if d_left is not None:
            res = locate_person(images["ir_left"], images["ir_right"], d_left.box, i_left, baseline, cfg)
            n_stereo = int(res.n_inliers) if res.valid else 0
            if res.valid:
                stereo_ok = True
                left_legs = res.legs
                est["stereo"] = _world_of_body(pose_s, res.point_body)
                methods = {res.centre_method}
                if res.features_point_body is not None:  # None: too few features, the legs' midpoint alone
                    est["stereo_features"] = _world_of_body(pose_s, res.features_point_body)
                    methods.add("features")
                noise_of = {m: (_stereo_parts(res, i_left, baseline, m, noise),
                                _stereo_model_scale(res, i_left, baseline, m)) for m in methods}
                parts, g = noise_of[res.centre_method]
                b = _stereo_terms(noise, res.centre_method)
                covs["stereo"] = _stereo_cov(parts, (b[0] * g[0], b[1] * g[1]), i_left, pose_s,
                                             _stereo_bearing(res, res.centre_method))
                if keep_rows:  # calibration: per method, the error along and across the line of sight, own
                    keys = {"features": "stereo_features", res.centre_method: "stereo"}  # variances, model scale
                    for method, key in ((m, keys[m]) for m in sorted(methods)):
                        err = _view_rotation(pose_s, i_left, _stereo_bearing(res, method)).T @ (est[key] - true_xy)
                        pm, gm = noise_of[method]
                        row_cal[f"stereo_{method}"] = [float(err[0]), float(err[1]), pm[0] ** 2, pm[1] ** 2, *gm]
                    if res.legs is not None and all(res.legs.ranged):  # the widths' ratio against the ranges'
                        row_cal["legs_radii"] = [*(float(r) for r in res.legs.radii_m),
                                                 *(float(w) for w in res.legs.widths_px)]
        n_od = 0
        if d_omni is not None:
            n_od = _od_features(images["omni"], d_omni.box, cfg)
            uo, vo, spread_o = ring_centre(images["omni"], d_omni.box, i_omni, settings)
            for name, d, info, img in (
                ("od_fusion", d_left, i_left, "ir_left"),
                ("od_right", d_right, i_right, "ir_right"),
            ):
                if d is None or (name == "od_right" and not settings.use_od_right):
                    continue
                up, vp = person_centre(images[img], d.box, info, settings)
                if name == "od_fusion" and settings.left_centre == "legs":  # the left image alone, stereo fit or not
                    bearing = (centre_bearing(left_legs) if left_legs is not None else
                               left_centre_bearing(images[img], d.box, info.fx, info.cx))
                    if bearing is not None:
                        up = info.cx + info.fx * math.tan(bearing)
                p = _intersect(uo, vo, i_omni, pose_o, up, vp, info, pose_s)
                if p is None:
                    continue
                jac = _ray_jacobians(uo, vo, i_omni, pose_o, up, vp, info, pose_s, p, spread_o)
                if jac is not None:
                    parts = _ray_cov_parts(*jac)
                    est[name], covs[name] = p, _ray_cov_of(*parts, noise.ring_sigma_px, noise.ray_sigma_px)
                    if keep_rows and name == "od_fusion":  # calibration: both rays' centre errors (px), the parts
                        r_o = math.hypot(uo - i_omni.cx, vo - i_omni.cy)
                        ring_true = _pixel_of(true_xy, pose_o, i_omni)
                        ring_err = math.remainder(math.atan2(vo - i_omni.cy, uo - i_omni.cx) - math.atan2(
                            ring_true[1] - i_omni.cy, ring_true[0] - i_omni.cx), 2 * math.pi) * r_o
                        row_cal["od_rays"] = [ring_err, spread_o * r_o, up - _pixel_of(true_xy, pose_s, info)[0]]
                        row_cal["od_fusion"] = [*(p - true_xy), *np.concatenate([c.ravel() for c in parts])]
        w_od, w_s = rel.update(n_od, n_stereo)

        row: dict[str, Any] = {
            "tick": k,
            "t": bs.t,
            "true_d_mm": true_d * 1e3,
            "speed": tgt.speed,
            "vis_left": _truth_vis(bs.truth, "ir_left"),
            "vis_right": _truth_vis(bs.truth, "ir_right"),
            "vis_omni": _truth_vis(bo.truth, "omni"),
            "stereo_ok": stereo_ok,
            "stereo_centre": res.centre_method if stereo_ok else None,
            "stereo_one_range": bool(stereo_ok and res.legs is not None and not all(res.legs.ranged)),
            "n_od": n_od,
            "n_stereo": n_stereo,
            "w_od": w_od,
        }
        if "stereo" in est and "od_fusion" in est:
            est["average"] = 0.5 * (est["stereo"] + est["od_fusion"])
        od = [s for s in ("od_fusion", "od_right") if s in est]
        map_in = dict(est)
        if len(od) == 2 and settings.od_pair_ci:  # the two share the O-D ray: correlated, so covariance intersection
            m, c = covariance_intersection((np.array([est[s] for s in od]), np.array([covs[s] for s in od])))
            map_in["od"], covs["od"] = np.asarray(m, float), np.asarray(c, float)
            od = ["od"]
        sources = [s for s in ("stereo", *od) if s in map_in]
        if sources:
            map_covs = {s: covs[s] for s in sources}
            features_stereo = stereo_ok and res.centre_method == "features"
            if (settings.map_reliability and "stereo" in map_covs and len(sources) > 1  # eq. 6 likelihood powers
                    and (features_stereo or settings.legs_reliability)):
                map_covs = {s: c / max(w_s if s == "stereo" else w_od, MIN_RELIABILITY) for s, c in map_covs.items()}
            fused = fuser.fuse([SensorEstimate(s, "thermal", map_in[s], map_covs[s], bs.t) for s in sources])
            if fused is not None:
                est["map"] = np.asarray(fused.xy, float)
                covs["map"] = np.asarray(fused.cov, float)
                row["map_weights"] = fused.weights
                map_gains = fused.gains
        if "stereo" in est or "od_fusion" in est:
            est["weighted_eq6"] = rel.weighted(est.get("od_fusion"), est.get("stereo"))
            weights = None
            shares = row.get("map_weights", {})
            if "stereo" in shares and "od_fusion" in est:  # the paper's MAP share, applied to the eq. 6 weights
                od_share = sum(max(shares.get(s, 0.0), 0.0) for s in ("od_fusion", "od"))
                weights = rel.scaled(od_share, max(shares["stereo"], 0.0))
                row["w_od_map"] = weights[0]
            if weights is not None and settings.weighted_gains:  # per direction: each sensor's MAP gain matrix
                g_od = sum(map_gains[s] for s in ("od_fusion", "od") if s in map_gains)
                est["weighted"] = rel.weighted_gains(est["od_fusion"], est["stereo"], g_od, map_gains["stereo"])
            else:
                est["weighted"] = rel.weighted(est.get("od_fusion"), est.get("stereo"), weights=weights)
        for name, p in est.items():
            row[f"{name}_signed_mm"] = (float(np.linalg.norm(p - cam_xy)) - true_d) * 1e3
            row[f"{name}_err_mm"] = abs(row[f"{name}_signed_mm"])
            row[f"{name}_pos_mm"] = float(np.linalg.norm(p - true_xy)) * 1e3
            if name in covs:  # scoring only: the claimed (or fused) covariance against the truth
                row[f"{name}_nees"] = nees(p - true_xy, covs[name])

        rng = None
        if tgt.speed < STATIC_SPEED_MPS:
            for name, nominal in RANGES.items():
                if abs(row["true_d_mm"] - nominal) <= RANGE_TOL_MM:
                    rng = name
        row["range"] = rng
        if rng is not None:
            last_static_tick = k
        row["occlusion"] = bool(
            rng is None
            and last_static_tick >= 0
            and any(r["range"] == "close" for r in rows + [row])
            and (min(row["vis_left"], row["vis_right"]) < OCCLUSION_VISIBLE or not stereo_ok)
            and row["vis_omni"] >= OD_SEES_VISIBLE
            and ("stereo" in est or "od_fusion" in est)
        )
        if keep_rows:  # and what the fusion saw, to study other fusions offline
            row["cal"] = row_cal
            row["est"] = {n: [float(v) for v in p] for n, p in est.items()}
            row["covs"] = {n: np.asarray(c, float).tolist() for n, c in covs.items()}
            row["true_xy"], row["cam_xy"] = true_xy.tolist(), cam_xy.tolist()
            row["view_th"] = float(pose_s[2]) + float(i_left.yaw_rad) - (
                _stereo_bearing(res, res.centre_method) if stereo_ok else 0.0)
        rows.append(row)
        if progress and (k % 20 == 0 or k == n_ticks - 1):
            print(
                f"\rtmf: tick {k + 1}/{n_ticks} ({time.perf_counter() - t0:.0f} s)", end="", file=sys.stderr, flush=True
            )
    if progress:
        print(file=sys.stderr)
    out = _summarise(rows, n_ticks, time.perf_counter() - t0, settings)
    out["profile"] = {"name": settings.profile, **profile_report}
    if keep_rows:
        out["rows"] = rows
    return out


def _stat(rows, key) -> float | None:
    return _mean([r.get(key) for r in rows])


def _summarise(rows: list[dict], n_ticks: int, wall_s: float, settings: TmfSettings) -> dict:
    noise = settings.noise
    ranges: dict[str, dict] = {}
    for name in ("close", "medium", "long"):
        sel = [r for r in rows if r["range"] == name]
        both = [r for r in sel if "stereo_err_mm" in r and "od_fusion_err_mm" in r]
        entry: dict[str, Any] = {"n": len(both), "n_ticks": len(sel)}
        for m in ("stereo", "stereo_features", "od_fusion", "average", "map"):
            entry[f"{m}_mm"] = _stat(both, f"{m}_err_mm")
            entry[f"{m}_pos_mm"] = _stat(both, f"{m}_pos_mm")
            entry[f"{m}_signed_mm"] = _stat(both, f"{m}_signed_mm")  # mean estimated minus true distance
            if m not in ("average", "stereo_features"):
                entry[f"{m}_nees"] = _stat(both, f"{m}_nees")
        entry["stereo_legs_fraction"] = _mean([1.0 if r.get("stereo_centre") == "legs" else 0.0 for r in both])
        entry["n_stereo_only"] = sum(1 for r in sel if "stereo_err_mm" in r)
        entry["n_od_fusion_only"] = sum(1 for r in sel if "od_fusion_err_mm" in r)
        entry["map_uses_od_right"] = sum(1 for r in both if {"od_right", "od"} & set(r.get("map_weights", {})))
        ranges[name] = entry
    occ = [r for r in rows if r["occlusion"]]
    occ_both = [r for r in occ if "stereo_err_mm" in r and "od_fusion_err_mm" in r]
    occlusion = {
        "n": len(occ),
        "stereo_mm": _stat(occ, "stereo_err_mm"),
        "stereo_features_mm": _stat(occ, "stereo_features_err_mm"),
        "od_fusion_mm": _stat(occ, "od_fusion_err_mm"),
        "weighted_mm": _stat(occ, "weighted_err_mm"),
        "weighted_eq6_mm": _stat(occ, "weighted_eq6_err_mm"),
        "stereo_legs_fraction": _mean([1.0 if r.get("stereo_centre") == "legs" else 0.0 for r in occ
                                       if "stereo_err_mm" in r]),
        "stereo_one_range_fraction": _mean([1.0 if r.get("stereo_one_range") else 0.0 for r in occ
                                            if "stereo_err_mm" in r]),
        "n_stereo": sum(1 for r in occ if "stereo_err_mm" in r),
        "n_od_fusion": sum(1 for r in occ if "od_fusion_err_mm" in r),
        "n_weighted": sum(1 for r in occ if "weighted_err_mm" in r),
        "both": {
            "n": len(occ_both),
            "stereo_mm": _stat(occ_both, "stereo_err_mm"),
            "od_fusion_mm": _stat(occ_both, "od_fusion_err_mm"),
            "weighted_mm": _stat(occ_both, "weighted_err_mm"),
            "weighted_eq6_mm": _stat(occ_both, "weighted_eq6_err_mm"),
        },
        "stereo_pos_mm": _stat(occ, "stereo_pos_mm"),
        "od_fusion_pos_mm": _stat(occ, "od_fusion_pos_mm"),
        "weighted_pos_mm": _stat(occ, "weighted_pos_mm"),
        "avg_features_stereo": _stat(occ, "n_stereo"),
        "avg_features_od": _stat(occ, "n_od"),
        "mean_w_od": _stat(occ, "w_od"),
        "mean_w_od_map": _stat(occ, "w_od_map"),
        "ticks": [r["tick"] for r in occ],
    }
    goals = {}
    for name, e in ranges.items():
        if e["n"]:
            goals[f"map_below_both_{name}"] = bool(e["map_mm"] < min(e["stereo_mm"], e["od_fusion_mm"]))
    if occlusion["n"]:
        singles = [v for v in (occlusion["stereo_mm"], occlusion["od_fusion_mm"]) if v is not None]
        if singles and occlusion["weighted_mm"] is not None:
            goals["weighted_at_or_below_better_single"] = bool(occlusion["weighted_mm"] <= min(singles) + 1e-9)
    return {
        "scenario": settings.scenario,
        "ticks": n_ticks,
        "wall_s": wall_s,
        "ranges": ranges,
        "occlusion": occlusion,
        "goals": goals,
        "paper": PAPER,
        "notes": [
            ("robot poses: simulator ground truth (the paper's robots are static and calibrated)"
             if settings.profile == "ideal" or settings.realistic.pose is None else
             "robot poses: each robot's floor survey (realistic profile), scored against the truth"),
            "distance: ground-plane distance from the ir_left optical centre; error |est - true| in mm; *_signed_mm "
            "its mean with the sign (negative: short); *_pos_mm is the 2-D position error",
            "range means over ticks where both stereo and O-D fusion give an estimate (n); occlusion means over each "
            "method's own ticks (n_*), 'both' on the common ticks",
            "O-D fusion: rays projected to the ground plane before triangulate()",
            "MAP: MapFuser(map, average prior, blend 0) over each source's own covariance"
            + (", divided by its eq. 6 reliability weight" if settings.map_reliability else "")
            + ("; third source O-D ray x ir_right ray" if settings.use_od_right else ""),
            f"noise model (calibrated on trials 1000-1015, never these ticks' truth): ray {noise.ray_sigma_px:g} px, "
            f"ring {noise.ring_sigma_px:g} px, "
            f"stereo body offset {noise.stereo_body_depth_m * 1e3:.1f} mm along the line of sight, "
            f"{noise.stereo_body_lateral_m * 1e3:.1f} mm across (features); legs' midpoint "
            f"{noise.legs_disparity_px:g} px of disparity, {noise.legs_column_px:g} px of column noise, "
            f"{noise.legs_width_px:g} px on a leg's width (one leg hidden from ir_right)",
            "stereo: the midpoint of the legs' axes from their silhouettes "
            f"(StereoConfig(centre={settings.stereo_centre!r})), else the paper's median of the matched features; "
            "stereo_features: the features' point on every stereo tick",
            "*_nees: mean NEES of the claimed (MAP: fused) covariance against the truth; 2 when honest",
            "ray centres: ir_left, the legs' midpoint from the left image alone where it shows two legs, else the "
            "warm-pixel (heat signature) centre in the box; ring image: the midpoint of two cylinders fitted to the "
            "legs below the camera's horizon",
            "n_od: min-eigenvalue features (goodFeaturesToTrack, warm mask) in the ring-image detection box",
            "weighted: the eq. 6 count weights times each sensor's share in that tick's MAP fusion, renormalised "
            "(the paper's 'MAP estimation proportionally applied to the visual weighted target position'), "
            + ("the share per direction (each sensor's MAP gain matrix); " if settings.weighted_gains else "")
            + "weighted_eq6: the count weights alone; mean_w_od_map: the scalar share (half the gain's trace)",
            "one run is one stance of the person: its errors are mostly fixed offsets; --trials N compares the "
            "methods over N drawn stances",
        ],
    }


# -- the tables ------------------------------------------------------------------------------------------------
def _f(v, nd=1) -> str:
    return "   n/a" if v is None else f"{v:6.{nd}f}"


def format_tables(out: dict) -> str:
    p4, p5, p7 = out["paper"]["table_iv"], out["paper"]["table_v"], out["paper"]["table_vii"]
    lines = [
        "TMF Tables IV / VII: mean |distance error| (mm), paper vs this simulation (stereo here: the legs' midpoint; "
        "feat.: the paper's median of the matched features)",
        f"{'range':8s} {'n':>4s} | {'stereo':>20s} | {'O-D fusion':>13s} | {'average':>13s} | {'MAP':>13s}",
        f"{'':8s} {'':>4s} | {'paper   sim  feat.':>20s} | {'paper   sim':>13s} | {'paper   sim':>13s} | "
        f"{'paper   sim':>13s}",
    ]
    for name in ("close", "medium", "long"):
        e = out["ranges"][name]
        pav = p7["average"].get(f"{name}_mm")
        pmap = p7["map"].get(f"{name}_mm")
        lines.append(
            f"{name:8s} {e['n']:4d} | {_f(p4[name]['stereo_mm'])} {_f(e['stereo_mm'])} {_f(e['stereo_features_mm'])} | "
            f"{_f(p4[name]['od_fusion_mm'])} {_f(e['od_fusion_mm'])} | {_f(pav)} {_f(e['average_mm'])} | "
            f"{_f(pmap)} {_f(e['map_mm'])}"
        )
    o = out["occlusion"]
    lines += [
        "",
        "TMF Table V: occlusion, mean |distance error| (mm) over each method's ticks",
        f"{'method':12s} {'paper':>7s} {'sim':>7s} {'n':>4s}  features(paper/sim)",
        f"{'stereo':12s} {_f(p5['stereo']['error_mm']):>7s} {_f(o['stereo_mm']):>7s} {o['n_stereo']:4d}  "
        f"{p5['stereo']['avg_features']}/{_f(o['avg_features_stereo'])}  (legs' midpoint on "
        f"{_f(100 * (o['stereo_legs_fraction'] or 0.0), 0).strip()} % of the ticks)",
        f"{'  features':12s} {'':>7s} {_f(o['stereo_features_mm']):>7s} {o['n_stereo']:4d}  (the paper's median)",
        f"{'O-D fusion':12s} {_f(p5['od_fusion']['error_mm']):>7s} {_f(o['od_fusion_mm']):>7s} "
        f"{o['n_od_fusion']:4d}  {p5['od_fusion']['avg_features']}/{_f(o['avg_features_od'])}",
        f"{'weighted':12s} {_f(p5['weighted']['error_mm']):>7s} {_f(o['weighted_mm']):>7s} "
        f"{o['n_weighted']:4d}  (eq. 6 x MAP share: mean w_OD {_f(o['mean_w_od_map'], 2)})",
        f"{'  eq. 6 only':12s} {'':>7s} {_f(o['weighted_eq6_mm']):>7s} {o['n_weighted']:4d}  "
        f"(feature counts alone: mean w_OD {_f(o['mean_w_od'], 2)})",
        f"occlusion ticks: {o['n']}; on the {o['both']['n']} ticks with both: stereo {_f(o['both']['stereo_mm'])}, "
        f"O-D fusion {_f(o['both']['od_fusion_mm'])}, weighted {_f(o['both']['weighted_mm'])} "
        f"(eq. 6 only {_f(o['both']['weighted_eq6_mm'])})",
        "",
        "goals: " + (", ".join(f"{k}={'met' if v else 'MISSED'}" for k, v in out["goals"].items()) or "n/a"),
    ]
    lines += [f"note: {n}" for n in out["notes"]]
    return "\n".join(lines)
