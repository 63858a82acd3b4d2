"""Stereo IR person range (TMF eq. 3) on hand values and on simulated thermal stereo frames."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from perception.frames import CameraInfo
from perception.stereo_thermal import StereoConfig, StereoResult, depth_from_disparity, locate_person
from sim_fixtures.builder import box, build_scenario, human, tracker
from sim_fixtures.simulator import Simulator

ROBOT = (1.0, 2.9, 0.0)  # the stereo_ir left camera sits at body (0.05, 0.10): world (1.05, 3.0), looking along +x
CAM_X, CAM_Y = 1.05, 3.0
BASELINE = 0.20  # STEREO_IR_DEFAULT
RANGES = (0.762, 1.3, 1.701, 3.0)  # the paper's close, medium and long ranges (Table VI), and farther
# measured with the defaults over 4 seeds x 2 lateral offsets (+-0.1 m): worst |error| against the person's
# centre was 0.6, 17.2, 6.7 and 25.4 mm at these ranges; the tests allow 2 % of range
REL_TOL = 0.02


def _frame(range_m: float, obstacles=(), seed: int = 0):
    sc = build_scenario(target=human([(CAM_X + range_m, CAM_Y)], speed=0.4), obstacles=list(obstacles),
                        robots=[tracker(ROBOT, sensors=("stereo_ir",))], duration_s=1.0, seed=seed)
    sim = Simulator(sc)
    b = sim.reset()["tracker"]
    infos = sim.camera_infos()["tracker"]
    boxes = {cam: next((t for t in b.truth.boxes.get(cam, []) if t.actor == "target"), None)
             for cam in ("ir_left", "ir_right")}
    return b, infos, boxes


@pytest.fixture(scope="module")
def frames():
    return {r: _frame(r) for r in RANGES}


# -- eq. 3 ------------------------------------------------------------------------------------------------------
def test_depth_from_disparity_hand_values():
    # f = 700 px, B = 0.2 m: d = 140 px -> 1 m, d = 70 px -> 2 m, d = 14 px -> 10 m
    z = depth_from_disparity([140.0, 70.0, 14.0], 700.0, 0.2)
    np.testing.assert_allclose(z, [1.0, 2.0, 10.0])
    assert depth_from_disparity(35.0, 700.0, 0.2) == pytest.approx(4.0)
    # the paper's ranges with this simulator's thermal pair: f = 320 / tan(25 deg) = 686.24 px
    f = 320.0 / np.tan(np.radians(25.0))
    for r in RANGES:
        assert depth_from_disparity(f * BASELINE / r, f, BASELINE) == pytest.approx(r)


def test_depth_from_disparity_vectorised_and_nonpositive():
    d = np.array([[10.0, 0.0], [-3.0, np.nan]])
    z = depth_from_disparity(d, 500.0, 0.1)
    assert z.shape == (2, 2)
    assert z[0, 0] == pytest.approx(5.0)
    assert np.isnan(z[0, 1]) and np.isnan(z[1, 0]) and np.isnan(z[1, 1])


@pytest.mark.parametrize("f, b", [(0.0, 0.2), (-1.0, 0.2), (700.0, 0.0), (700.0, np.nan), (np.inf, 0.2)])
def test_depth_from_disparity_refuses_bad_calibration(f, b):
    with pytest.raises(ValueError):
        depth_from_disparity(10.0, f, b)


# -- config -----------------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kw", [
    {"max_features": 0}, {"max_features": 2.5}, {"quality_level": 0.0}, {"quality_level": 1.0},
    {"min_disparity_px": 0.0}, {"min_disparity_px": 50.0, "max_disparity_px": 40.0}, {"max_vertical_px": -1.0},
    {"lk_window": 10}, {"lk_window": 1}, {"min_matches": 0}, {"mad_k": 0.0}, {"min_score": 2.0},
    {"lr_tolerance_px": 0.0}, {"min_distance_px": float("nan")}, {"max_features": True},
])
def test_config_validation(kw):
    with pytest.raises(ValueError, match="StereoConfig"):
        StereoConfig(**kw)


def test_config_default_is_valid_and_frozen():
    cfg = StereoConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.max_features = 5  # type: ignore[misc]


# -- simulator frames -------------------------------------------------------------------------------------------
@pytest.mark.parametrize("range_m", RANGES)
def test_depth_on_simulated_person(frames, range_m):
    b, infos, boxes = frames[range_m]
    info = infos["ir_left"]
    assert boxes["ir_left"] is not None
    res = locate_person(b.images["ir_left"], b.images["ir_right"], boxes["ir_left"].box, info, BASELINE)
    assert isinstance(res, StereoResult)
    assert res.valid, res.reason
    truth = b.truth.actors["target"]
    z_true = truth.x - CAM_X  # on the optical axis: depth of the person's centre
    err = res.depth_m - z_true
    assert abs(err) < REL_TOL * z_true, f"range {range_m}: error {1000 * err:.1f} mm"
    assert res.n_features >= 20
    assert 10 <= res.n_inliers <= res.n_matched <= res.n_features
    assert res.disparities.shape == (res.n_matched,) and np.all(res.disparities > 0)
    assert res.inliers.shape == (res.n_matched,)
    # optical frame: z is the depth; the person stands on the axis, below the camera's head height at close range
    assert res.point_cam.shape == (3,) and res.point_cam[2] == pytest.approx(res.depth_m)
    assert abs(res.point_cam[0]) < 0.15
    # body frame: x forward, y left; the person is at world (CAM_X + range, 3.0), the robot at (1.0, 2.9)
    assert res.point_body[0] == pytest.approx(truth.x - ROBOT[0], abs=REL_TOL * z_true + 0.01)
    assert res.point_body[1] == pytest.approx(truth.y - ROBOT[1], abs=0.15)
    assert 0.0 < res.point_body[2] < 1.75


def test_person_hidden_from_right_camera_is_invalid(frames):
    # a narrow pillar 0.3 m in front of the right camera only: the person vanishes from the right image
    r = 1.701
    b, infos, boxes = _frame(r, obstacles=[box((CAM_X + 0.3, 2.83), (0.05, 0.12, 2.0))])
    assert boxes["ir_left"] is not None and boxes["ir_left"].visible_fraction > 0.9
    assert boxes["ir_right"] is None or boxes["ir_right"].box is None
    res = locate_person(b.images["ir_left"], b.images["ir_right"], boxes["ir_left"].box, infos["ir_left"], BASELINE)
    clear = locate_person(*(frames[r][0].images[c] for c in ("ir_left", "ir_right")), frames[r][2]["ir_left"].box,
                          frames[r][1]["ir_left"], BASELINE)
    assert not res.valid and "min_matches" in res.reason
    assert res.point_cam is None and res.depth_m is None
    assert res.n_matched < 5 and res.n_matched < clear.n_matched / 4


def test_person_covered_in_right_image(frames):
    b, infos, boxes = frames[1.3]
    right = b.images["ir_right"].copy()
    right[:, :] = int(np.median(right))  # the whole right view blanked: no texture to match
    res = locate_person(b.images["ir_left"], right, boxes["ir_left"].box, infos["ir_left"], BASELINE)
    assert not res.valid and res.n_matched == 0
    # covering the person's box in the right image (with a margin, in a background grey) leaves nothing to match
    clear = locate_person(b.images["ir_left"], b.images["ir_right"], boxes["ir_left"].box, infos["ir_left"], BASELINE)
    assert clear.valid
    x, y, w, h = (int(v) for v in boxes["ir_right"].box)
    right = b.images["ir_right"].copy()
    right[y:y + h, max(x - 5, 0):x + w + 5] = int(np.median(right[:, x + w + 5:]))
    res = locate_person(b.images["ir_left"], right, boxes["ir_left"].box, infos["ir_left"], BASELINE)
    assert not res.valid and res.n_matched < 5, (res.n_matched, res.reason)


def test_box_off_image_and_empty_box(frames):
    b, infos, _ = frames[1.701]
    res = locate_person(b.images["ir_left"], b.images["ir_right"], (700.0, 10.0, 50.0, 50.0), infos["ir_left"],
                        BASELINE)
    assert not res.valid and "overlap" in res.reason
    flat = np.full_like(b.images["ir_left"], 90)
    res = locate_person(flat, flat, (100.0, 100.0, 50.0, 50.0), infos["ir_left"], BASELINE)
    assert not res.valid and res.n_features == 0


def test_bad_inputs_refused(frames):
    b, infos, boxes = frames[1.701]
    L, R, bx, info = b.images["ir_left"], b.images["ir_right"], boxes["ir_left"].box, infos["ir_left"]
    with pytest.raises(TypeError):
        locate_person(L.tolist(), R, bx, info, BASELINE)
    with pytest.raises(ValueError, match="grey"):
        locate_person(np.dstack([L, L, L]), R, bx, info, BASELINE)
    with pytest.raises(ValueError, match="uint8"):
        locate_person(L.astype(np.float32), R, bx, info, BASELINE)
    with pytest.raises(ValueError, match="differ"):
        locate_person(L, R[:, :600], bx, info, BASELINE)
    with pytest.raises(ValueError, match="info_left"):
        locate_person(L[:240, :320], R[:240, :320], bx, info, BASELINE)
    with pytest.raises(TypeError):
        locate_person(L, R, None, info, BASELINE)
    with pytest.raises(TypeError):
        locate_person(L, R, (1.0, 2.0, 3.0), info, BASELINE)
    with pytest.raises(ValueError):
        locate_person(L, R, (1.0, 2.0, 0.0, 10.0), info, BASELINE)
    with pytest.raises(ValueError):
        locate_person(L, R, (1.0, float("nan"), 10.0, 10.0), info, BASELINE)
    for bad in (0.0, -0.2, float("nan"), "0.2"):
        with pytest.raises(ValueError, match="baseline"):
            locate_person(L, R, bx, info, bad)
    with pytest.raises(TypeError):
        locate_person(L, R, bx, {"fx": 686.0}, BASELINE)
    omni = CameraInfo("omni", "omni", 640, 480, 300.0, 300.0, 320.0, 240.0, xi=0.95)
    with pytest.raises(ValueError, match="pinhole"):
        locate_person(L, R, bx, omni, BASELINE)
    with pytest.raises(TypeError):
        locate_person(L, R, bx, info, BASELINE, config={"max_features": 10})


def test_fewer_features_with_stricter_config(frames):
    b, infos, boxes = frames[3.0]
    args = (b.images["ir_left"], b.images["ir_right"], boxes["ir_left"].box, infos["ir_left"], BASELINE)
    few = locate_person(*args, StereoConfig(max_features=10))
    assert few.n_features <= 10
    strict = locate_person(*args, StereoConfig(min_matches=500))
    assert not strict.valid and "min_matches" in strict.reason and strict.n_matched > 0


def test_box_pixels_clips_to_the_image():
    from perception.frames import box_pixels

    assert box_pixels((10.4, 20.6, 5.2, 3.0), 640, 480) == (10, 20, 16, 24)
    assert box_pixels((-5.0, -2.5, 20.0, 10.0), 640, 480) == (0, 0, 15, 8)
    assert box_pixels((630.0, 470.0, 50.0, 50.0), 640, 480) == (630, 470, 640, 480)
    x0, _, x1, _ = box_pixels((700.0, 0.0, 10.0, 10.0), 640, 480)
    assert x1 - x0 <= 0  # off the image: an empty span
