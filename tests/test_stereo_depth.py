"""Calibrated dense stereo depth (perception.depth.stereo_sgbm) on data nobody here wrote, Middlebury's Motorcycle
pair as scikit-image ships it, against its ground truth; the Q-based depth against a hand-made rectified pair;
the same principal-point term in the thermal stereo; and the ``stereo-depth`` command end to end."""

from __future__ import annotations

import dataclasses
import json

import cv2
import numpy as np
import pytest

from app.cli import main
from perception.calibration.stereo_formats import StereoCalibration, load_stereo_calibration
from perception.depth import DepthError, create_depth
from perception.depth.rectification import Rectification
from perception.depth.stereo_sgbm import StereoSgbmDepth
from perception.ranging.thermal_stereo import ThermalStereoRanging
from perception.stereo_thermal import StereoConfig, depth_from_disparity, locate_person

skimage_data = pytest.importorskip("skimage.data")

# scikit-image's stereo_motorcycle() docstring (Middlebury 2014, quarter size)
F_PX, CX, CY, DOFFS_PX, BASELINE_MM = 994.978, 311.193, 254.877, 31.086, 193.001
# the issue's bar, on the pixels with valid ground truth (a pixel without a depth counts as a miss)
MAX_MEDIAN_REL_ERROR = 0.02
MIN_WITHIN_5_PERCENT = 0.75


def _calib_txt(width: int, height: int) -> str:
    return (f"cam0=[{F_PX} 0 {CX}; 0 {F_PX} {CY}; 0 0 1]\ncam1=[{F_PX} 0 {CX + DOFFS_PX:.3f}; 0 {F_PX} {CY}; 0 0 1]\n"
            f"doffs={DOFFS_PX}\nbaseline={BASELINE_MM}\nwidth={width}\nheight={height}\nndisp=70\n")


@pytest.fixture(scope="module")
def motorcycle(tmp_path_factory):
    """The pair as BGR files and the calibration as a calib.txt, read back through the readers."""
    left_rgb, right_rgb, disp = skimage_data.stereo_motorcycle()
    d = tmp_path_factory.mktemp("motorcycle")
    left, right = np.ascontiguousarray(left_rgb[:, :, ::-1]), np.ascontiguousarray(right_rgb[:, :, ::-1])
    cv2.imwrite(str(d / "left.png"), left)
    cv2.imwrite(str(d / "right.png"), right)
    (d / "calib.txt").write_text(_calib_txt(left.shape[1], left.shape[0]))
    cal = load_stereo_calibration(d / "calib.txt")
    valid = np.isfinite(disp)  # invalid ground truth is inf
    truth_m = np.where(valid, F_PX * BASELINE_MM / 1000.0 / np.where(valid, disp + DOFFS_PX, 1.0), np.nan)
    return dataclasses.make_dataclass("M", ["dir", "left", "right", "disp", "valid", "truth_m", "cal"])(
        d, left, right, disp, valid, truth_m, cal)


def _scores(depth_m: np.ndarray, m) -> tuple[float, float]:
    """(median relative error, share within 5 %) over the valid ground truth; no depth counts as infinitely off."""
    with np.errstate(invalid="ignore"):
        rel = np.abs(depth_m[m.valid] - m.truth_m[m.valid]) / m.truth_m[m.valid]
    rel = np.where(np.isfinite(rel), rel, np.inf)
    return float(np.median(rel)), float(np.mean(rel <= 0.05))


@pytest.fixture(scope="module")
def sgbm(motorcycle):
    return create_depth("stereo_sgbm", calibration=motorcycle.cal).compute(motorcycle.left, motorcycle.right)


# -- Motorcycle ----------------------------------------------------------------------------------------------------
def test_motorcycle_depth_meets_the_bar(motorcycle, sgbm):
    # measured: median 0.32 %, 82.7 % within 5 %, 86.5 % of the image valid
    assert sgbm.depth_m.dtype == np.float32 and sgbm.depth_m.shape == motorcycle.valid.shape
    med, within = _scores(sgbm.depth_m, motorcycle)
    assert med <= MAX_MEDIAN_REL_ERROR, med
    assert within >= MIN_WITHIN_5_PERCENT, within
    assert 0.8 < sgbm.valid_fraction < 1.0
    # invalid is NaN, never 0 or inf; the left band no right pixel can match is invalid
    assert np.all(np.isnan(sgbm.depth_m) == np.isnan(sgbm.disparity_px))
    assert np.all(sgbm.depth_m[np.isfinite(sgbm.depth_m)] > 0)
    assert np.isnan(sgbm.depth_m[:, :60]).all()


def test_dropping_the_principal_point_offset_is_far_off(motorcycle, sgbm):
    """The old thermal formula, Z = f B / d: the issue measured 67-73 % median error. Measured here: 80.3 % on the
    ground truth's own disparities, 71.6 % on SGBM's where it has one."""
    b = BASELINE_MM / 1000.0
    on_truth = depth_from_disparity(motorcycle.disp[motorcycle.valid], F_PX, b)
    med_truth = float(np.median(np.abs(on_truth - motorcycle.truth_m[motorcycle.valid]) / motorcycle.truth_m[
        motorcycle.valid]))
    d = sgbm.disparity_px.astype(np.float64)
    old = depth_from_disparity(d, F_PX, b)
    matched = motorcycle.valid & np.isfinite(old)
    rel_old = np.abs(old[matched] - motorcycle.truth_m[matched]) / motorcycle.truth_m[matched]
    for med in (med_truth, float(np.median(rel_old))):
        assert 0.6 < med < 0.85, med
    assert np.mean(rel_old <= 0.05) < 0.01
    # with the offset, the thermal formula and Q agree on every pixel: two independent routes to one depth
    new = depth_from_disparity(d, F_PX, BASELINE_MM / 1000.0, DOFFS_PX)
    ok = np.isfinite(sgbm.depth_m)
    np.testing.assert_allclose(new[ok], sgbm.depth_m[ok], rtol=1e-5)


def test_motorcycle_with_wls(motorcycle):
    # measured: median 0.86 %, 82.3 % within 5 %, 91.4 % valid (the filter fills occlusions)
    res = StereoSgbmDepth(motorcycle.cal, wls=True).compute(motorcycle.left, motorcycle.right)
    med, within = _scores(res.depth_m, motorcycle)
    assert med <= MAX_MEDIAN_REL_ERROR and within >= MIN_WITHIN_5_PERCENT, (med, within)
    assert res.valid_fraction > 0.88


# -- a hand-made rectified pair ------------------------------------------------------------------------------------
def _texture(h: int, w: int, seed: int = 3) -> np.ndarray:
    rng = np.random.default_rng(seed)
    noise = rng.random((h, w)).astype(np.float32)
    return cv2.normalize(cv2.GaussianBlur(noise, (0, 0), 1.2), None, 0, 255, cv2.NORM_MINMAX).astype(np.uint8)


def _pinhole_pair(f: float, cx_l: float, cx_r: float, cy: float, b_m: float, w: int, h: int,
                  R: np.ndarray | None = None) -> StereoCalibration:
    K_l = np.array([[f, 0, cx_l], [0, f, cy], [0, 0, 1]])
    K_r = np.array([[f, 0, cx_r], [0, f, cy], [0, 0, 1]])
    R = np.eye(3) if R is None else R
    return StereoCalibration(K_l, np.zeros(5), K_r, np.zeros(5), R, R @ np.array([-b_m, 0.0, 0.0]), w, h)


@pytest.mark.parametrize("disparity_px", [8.0, 13.5])
def test_fronto_parallel_plane_at_known_depth(disparity_px):
    """A textured plane at Z, seen by two cameras whose principal points differ by 12 px: the right image is the
    left one shifted by d = f B / Z - doffs (left x matches right x - d). Depth must come back as Z, X and Y as
    the pinhole model puts them."""
    w, h, f, b, doffs = 320, 240, 400.0, 0.1, 12.0
    z_true = f * b / (disparity_px + doffs)
    left = _texture(h, w)
    shift = np.float32([[1, 0, -disparity_px], [0, 1, 0]])  # right(x) = left(x + d)
    right = cv2.warpAffine(left, shift, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    cal = _pinhole_pair(f, 160.0, 160.0 + doffs, 120.0, b, w, h)
    res = StereoSgbmDepth(cal, num_disparities=32, points=True).compute(left, right)
    inner = (slice(10, h - 10), slice(40, w - 10))  # clear of the left band and the borders
    z = res.depth_m[inner]
    assert np.mean(np.isfinite(z)) > 0.95
    assert np.nanmedian(z) == pytest.approx(z_true, rel=0.005)
    assert np.nanpercentile(np.abs(z - z_true) / z_true, 95) < 0.02
    assert np.nanmedian(res.disparity_px[inner]) == pytest.approx(disparity_px, abs=0.1)
    v, u = 200, 250
    x, y, zz = res.points_m[v, u]
    assert zz == pytest.approx(z_true, rel=0.02)
    assert x == pytest.approx((u - 160.0) * zz / f, rel=1e-4) and y == pytest.approx((v - 120.0) * zz / f, rel=1e-4)


def test_q_is_f_b_over_d_plus_doffs():
    cal = _pinhole_pair(400.0, 160.0, 172.0, 120.0, 0.1, 320, 240)
    rect = Rectification.from_calibration(cal)
    assert rect.doffs_px == pytest.approx(12.0, abs=1e-4) and rect.baseline_m == pytest.approx(0.1)
    d = np.array([[1.0, 8.0, 28.0, 88.0]], np.float32)
    z = cv2.reprojectImageTo3D(d, rect.Q)[0, :, 2]
    np.testing.assert_allclose(z, 400.0 * 0.1 / (d[0] + 12.0), rtol=1e-5)
    # a pair that comes rectified maps onto itself: identity maps
    assert (rect.maps_left[0][..., 0] == np.arange(320)).all() and (np.arange(240) == rect.maps_left[0][..., 1].T).all()


def test_rotated_right_camera_is_rectified():
    """The right camera turned 1.5 degrees about y and 0.5 about x: its image is the unturned one through the
    homography K R K^-1. After rectification the plane must come back at its depth in the left camera's frame."""
    w, h, f, b, d = 320, 240, 400.0, 0.1, 10.0
    z_true = f * b / d
    left = _texture(h, w, seed=5)
    right0 = cv2.warpAffine(left, np.float32([[1, 0, -d], [0, 1, 0]]), (w, h), borderMode=cv2.BORDER_REFLECT)
    R, _ = cv2.Rodrigues(np.radians([0.5, 1.5, 0.0]))
    cal = _pinhole_pair(f, 160.0, 160.0, 120.0, b, w, h, R)
    H = cal.K_right @ R @ np.linalg.inv(cal.K_right)
    right = cv2.warpPerspective(right0, H, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    res = StereoSgbmDepth(cal, num_disparities=48, points=True).compute(left, right)
    unrectified = StereoSgbmDepth(_pinhole_pair(f, 160.0, 160.0, 120.0, b, w, h), num_disparities=48)
    pts = res.points_m[30:h - 30, 70:w - 30].reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    assert len(pts) > 0.95 * (h - 60) * (w - 100)  # measured: all of them
    z_left = (pts @ Rectification.from_calibration(cal).R1)[:, 2]  # rectified -> left frame: R1^T X
    assert np.median(z_left) == pytest.approx(z_true, rel=0.002)  # measured: 0.2 mm off at 4 m
    assert np.percentile(np.abs(z_left - z_true), 95) < 0.005 * z_true
    # without the rotation the same images are matched along the wrong lines
    z_bad = unrectified.compute(left, right).depth_m[30:h - 30, 70:w - 30]
    assert np.nanmedian(np.abs(z_bad - z_true)) > 5 * np.median(np.abs(z_left - z_true))


def test_zed_calibration_goes_through(tmp_path):
    """A ZED file (5 distortion terms, a rotation) rectifies onto one column: Q has no offset term left."""
    from tests.test_stereo_formats import ZED_CONF

    (tmp_path / "SN1.conf").write_text(ZED_CONF)
    cal = load_stereo_calibration(tmp_path / "SN1.conf", image_size=(672, 376))
    src = StereoSgbmDepth(cal)
    assert src.rectification.doffs_px == pytest.approx(0.0, abs=1e-6)
    assert src.rectification.baseline_m == pytest.approx(cal.baseline_m, rel=1e-6)
    img = _texture(376, 672)
    res = src.compute(img, img)
    assert res.depth_m.shape == (376, 672) and res.depth_m.dtype == np.float32


# -- inputs and config ---------------------------------------------------------------------------------------------
def test_bad_images_and_config_refused(motorcycle):
    src = StereoSgbmDepth(motorcycle.cal)
    L, R = motorcycle.left, motorcycle.right
    with pytest.raises(DepthError, match="uint8"):
        src.compute(L.astype(np.float32), R)
    with pytest.raises(DepthError, match="right image is 740x500 but the calibration .* is for 741x500"):
        src.compute(L, R[:, :740])
    with pytest.raises(DepthError, match="HxW grey or HxWx3"):
        src.compute(np.dstack([L, L[:, :, :1]]), R)
    with pytest.raises(DepthError, match="numpy"):
        src.compute(L.tolist(), R)
    grey = src.compute(cv2.cvtColor(L, cv2.COLOR_BGR2GRAY), cv2.cvtColor(R, cv2.COLOR_BGR2GRAY))
    np.testing.assert_array_equal(np.isnan(grey.depth_m), np.isnan(src.compute(L, R).depth_m))
    for kw, needle in [({"num_disparities": 50}, "multiple of 16"), ({"block_size": 4}, "odd"),
                       ({"mode": "fast"}, "mode must be one of"), ({"num_disparities": 800}, "below the image width"),
                       ({"wls_lambda": float("nan")}, "wls_lambda"), ({"block_size": 5.0}, "must be an int")]:
        with pytest.raises(DepthError, match=needle):
            create_depth("stereo_sgbm", calibration=motorcycle.cal, **kw)
    with pytest.raises(DepthError, match="unknown depth source 'zed'"):
        create_depth("zed", calibration=motorcycle.cal)
    with pytest.raises(DepthError, match="unknown config key"):
        create_depth("stereo_sgbm", calibration=motorcycle.cal, blocksize=5)
    with pytest.raises(DepthError, match="missing required config key"):
        create_depth("stereo_sgbm")


# -- the thermal stereo's principal-point term --------------------------------------------------------------------
def test_thermal_depth_from_disparity_with_offset():
    # f = 700 px, B = 0.2 m: d + doffs = 140 px -> 1 m
    np.testing.assert_allclose(depth_from_disparity([110.0, 40.0], 700.0, 0.2, doffs_px=30.0), [1.0, 2.0])
    assert depth_from_disparity(50.0, 700.0, 0.2, doffs_px=-10.0) == pytest.approx(3.5)
    z = depth_from_disparity([-30.0, -31.0, 5.0], 700.0, 0.2, doffs_px=30.0)
    assert np.isnan(z[0]) and np.isnan(z[1]) and z[2] == pytest.approx(4.0)
    with pytest.raises(ValueError, match="doffs_px"):
        depth_from_disparity(10.0, 700.0, 0.2, doffs_px=float("inf"))


@pytest.fixture(scope="module")
def thermal_frame():
    from sim_fixtures.builder import build_scenario, human, tracker
    from sim_fixtures.simulator import Simulator

    sc = build_scenario(target=human([(1.05 + 1.3, 3.0)], speed=0.4), robots=[tracker((1.0, 2.9, 0.0),
                        sensors=("stereo_ir",))], duration_s=1.0, seed=0)
    sim = Simulator(sc)
    b = sim.reset()["tracker"]
    infos = sim.camera_infos()["tracker"]
    box = next(t for t in b.truth.boxes["ir_left"] if t.actor == "target").box
    return b, infos, box


def _shifted(img: np.ndarray, k: int) -> np.ndarray:
    """The image a camera with its principal point k px further right sees: content moved k px right."""
    out = np.full_like(img, int(np.median(img)))
    out[:, k:] = img[:, :-k]
    return out


@pytest.mark.parametrize("centre", ["features", "legs"])
def test_thermal_stereo_uses_the_offset(thermal_frame, centre):
    """The right image moved 9 px, as a right camera whose principal point sits 9 px further right sees it: with
    doffs = 9 the person's range is what it was (features and legs alike); without, it is off."""
    b, infos, box = thermal_frame
    left, right, info = b.images["ir_left"], b.images["ir_right"], infos["ir_left"]
    cfg = StereoConfig(centre=centre)
    base = locate_person(left, right, box, info, 0.2, cfg)
    moved = _shifted(right, 9)
    same = locate_person(left, moved, box, info, 0.2, cfg, doffs_px=9.0)
    wrong = locate_person(left, moved, box, info, 0.2, cfg)
    assert base.valid and same.valid and base.centre_method == same.centre_method == centre
    assert same.depth_m == pytest.approx(base.depth_m, abs=1e-3)
    assert abs(wrong.depth_m - base.depth_m) > 0.05
    # the ranging plugin takes doffs from the two cameras' calibration (right.cx - left.cx)
    cams = {**infos, "ir_right": dataclasses.replace(infos["ir_right"], cx=infos["ir_right"].cx + 9.0)}
    frame = dataclasses.replace(b, images={**b.images, "ir_right": moved})
    m = ThermalStereoRanging(cameras=cams, stereo_centre=centre).measure(frame, box, info, np.zeros(3), None, 0.0)
    ref = ThermalStereoRanging(cameras=infos, stereo_centre=centre).measure(b, box, info, np.zeros(3), None, 0.0)
    assert m.depth is not None and m.depth.depth_m == pytest.approx(ref.depth.depth_m, abs=1e-3)


# -- the command ---------------------------------------------------------------------------------------------------
def test_stereo_depth_command(motorcycle, tmp_path, capsys):
    d = motorcycle.dir
    out, png = tmp_path / "depth.npy", tmp_path / "depth.png"
    code = main(["stereo-depth", "--left", str(d / "left.png"), "--right", str(d / "right.png"),
                 "--calibration", str(d / "calib.txt"), "--out", str(out), "--png", str(png), "--json"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    depth = np.load(out)
    assert depth.dtype == np.float32 and depth.shape == (500, 741)
    assert summary["valid_fraction"] == pytest.approx(np.mean(np.isfinite(depth)), abs=1e-4)
    assert summary["median_m"] == pytest.approx(float(np.nanmedian(depth)), abs=1e-4)
    assert summary["ms"] > 0 and summary["doffs_px"] == pytest.approx(DOFFS_PX, abs=1e-3)
    assert _scores(depth, motorcycle)[0] <= MAX_MEDIAN_REL_ERROR
    picture = cv2.imread(str(png))
    assert picture.shape == (500, 741, 3)
    assert (picture[np.isnan(depth)] == 0).all() and picture[np.isfinite(depth)].any(axis=1).mean() > 0.99


@pytest.mark.parametrize("which, needle", [("left", "cannot read the left image"),
                                           ("calibration", "calib.txt: missing key 'cam0'")])
def test_stereo_depth_command_refuses_bad_input(motorcycle, tmp_path, capsys, which, needle):
    d = motorcycle.dir
    args = {"left": d / "left.png", "right": d / "right.png", "calibration": d / "calib.txt"}
    if which == "left":
        args["left"] = tmp_path / "missing.png"
    else:
        args["calibration"] = tmp_path / "calib.txt"
        args["calibration"].write_text("cam1=[1 0 1; 0 1 1; 0 0 1]\nbaseline=193\n")
    argv = ["stereo-depth", "--out", str(tmp_path / "d.npy")]
    for k, v in args.items():
        argv += [f"--{k}", str(v)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0]
    assert not (tmp_path / "d.npy").exists()
