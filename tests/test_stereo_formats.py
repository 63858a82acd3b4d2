"""Stereo calibration files (Middlebury calib.txt, ZED SN<serial>.conf, the project's own) into StereoCalibration,
and every bad file refused with the file and the key named."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from perception.calibration import CalibrationError
from perception.calibration.calibration_file import (
    CalibrationFile,
    CameraCalibration,
    StereoExtrinsics,
    write_calibration,
)
from perception.calibration.stereo_formats import (
    StereoCalibration,
    from_calibration_file,
    load_middlebury,
    load_stereo_calibration,
    load_zed_conf,
)

# Middlebury 2014 Motorcycle at quarter size, as scikit-image's stereo_motorcycle() docstring gives it
MOTORCYCLE_CALIB = """cam0=[994.978 0 311.193; 0 994.978 254.877; 0 0 1]
cam1=[994.978 0 342.279; 0 994.978 254.877; 0 0 1]
doffs=31.086
baseline=193.001
width=741
height=500
ndisp=70
isint=0
vmin=8
vmax=60
"""

# the layout of a Stereolabs factory file (values made up, of a ZED 2's size); HD and VGA are enough here
ZED_CONF = """[LEFT_CAM_HD]
fx=528.43
fy=528.235
cx=645.79
cy=358.561
k1=-0.0410725
k2=0.00979542
p1=0.000199081
p2=-0.000341474
k3=-0.00488238

[RIGHT_CAM_HD]
fx=527.79
fy=527.595
cx=642.35
cy=362.4485
k1=-0.0405346
k2=0.00886154
p1=-0.000133698
p2=0.000212471
k3=-0.00450325

[LEFT_CAM_VGA]
fx=264.215
fy=264.1175
cx=339.395
cy=190.7805
k1=-0.0410725
k2=0.00979542
p1=0.000199081
p2=-0.000341474
k3=-0.00488238

[RIGHT_CAM_VGA]
fx=263.895
fy=263.7975
cx=337.675
cy=192.72425
k1=-0.0405346
k2=0.00886154
p1=-0.000133698
p2=0.000212471
k3=-0.00450325

[STEREO]
Baseline=119.883
TY=0.0852
TZ=-0.1436
CV_HD=0.00712
CV_VGA=0.00712
RX_HD=0.00108
RX_VGA=0.00108
RZ_HD=-0.00034
RZ_VGA=-0.00034

[MISC]
Sensor_ID=1
"""


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


# -- Middlebury --------------------------------------------------------------------------------------------------
def test_middlebury_motorcycle(tmp_path):
    cal = load_middlebury(_write(tmp_path, "calib.txt", MOTORCYCLE_CALIB))
    assert isinstance(cal, StereoCalibration) and cal.kind == "middlebury"
    assert cal.image_size == (741, 500) and cal.ndisp == 70
    np.testing.assert_allclose(cal.K_left, [[994.978, 0, 311.193], [0, 994.978, 254.877], [0, 0, 1]])
    assert cal.K_right[0, 2] == pytest.approx(342.279)
    assert cal.doffs_px == pytest.approx(31.086, abs=1e-9)
    assert cal.baseline_m == pytest.approx(0.193001)
    np.testing.assert_allclose(cal.T, [-0.193001, 0.0, 0.0])  # X_right = X_left - (B, 0, 0): right camera at +x
    np.testing.assert_array_equal(cal.R, np.eye(3))
    assert not cal.dist_left.any() and not cal.dist_right.any()
    assert load_stereo_calibration(tmp_path / "calib.txt").K_right[0, 2] == pytest.approx(342.279)


def _swap(line_start: str, new: str | None) -> str:
    lines = [ln for ln in MOTORCYCLE_CALIB.splitlines() if not ln.startswith(line_start)]
    return "\n".join(lines + ([new] if new else [])) + "\n"


@pytest.mark.parametrize("text, needle", [
    (_swap("cam0", None), "missing key 'cam0'"),
    (_swap("baseline", None), "missing key 'baseline'"),
    (_swap("width", None), "missing key 'width'"),
    (_swap("cam0", "cam0=[994.978 0 311.193; 0 994.978 254.877]"), "cam0 must be a 3x3 matrix"),
    (_swap("cam1", "cam1=[994.978 0 nan; 0 994.978 254.877; 0 0 1]"), "cam1 must be finite"),
    (_swap("cam1", "cam1=[994.978 0 inf; 0 994.978 254.877; 0 0 1]"), "cam1 must be finite"),
    (_swap("cam1", "cam1=[994.978 0 x; 0 994.978 254.877; 0 0 1]"), "cam1 must be a number"),
    (_swap("baseline", "baseline=nan"), "baseline must be finite"),
    (_swap("baseline", "baseline=-193"), "baseline must be > 0"),
    (_swap("doffs", "doffs=30.0"), "doffs 30.0 disagrees"),
    (_swap("width", "width=741.5"), "width must be a positive integer"),
    (_swap("height", "height=0"), "height must be a positive integer"),
    (_swap("cam0", "cam0=[0 0 311.193; 0 994.978 254.877; 0 0 1]"), "focal lengths must be > 0"),
    (_swap("cam1", "cam1=[994.978 0 342.279; 0 994.978 260.0; 0 0 1]"), "share fy and cy"),
    (MOTORCYCLE_CALIB + "this line has no equals sign\n", "is not key=value"),
])
def test_middlebury_refuses_bad_files(tmp_path, text, needle):
    path = _write(tmp_path, "calib.txt", text)
    with pytest.raises(CalibrationError) as exc:
        load_middlebury(path)
    assert str(path) in str(exc.value) and needle in str(exc.value)


# -- ZED ---------------------------------------------------------------------------------------------------------
def test_zed_conf_hd_and_by_image_size(tmp_path):
    path = _write(tmp_path, "SN12345678.conf", ZED_CONF)
    cal = load_zed_conf(path)  # HD by default
    assert cal.kind == "zed" and cal.image_size == (1280, 720)
    np.testing.assert_allclose(cal.K_left, [[528.43, 0, 645.79], [0, 528.235, 358.561], [0, 0, 1]])
    np.testing.assert_allclose(cal.dist_right, [-0.0405346, 0.00886154, -0.000133698, 0.000212471, -0.00450325])
    # Stereolabs' reading: T = -(Baseline, TY, TZ) in mm, R = Rodrigues(RX, CV, RZ)
    np.testing.assert_allclose(cal.T, [-0.119883, -0.0000852, 0.0001436])
    # the Rodrigues vector by hand: angle |r| about r / |r|
    r = np.array([0.00108, 0.00712, -0.00034])
    th = float(np.linalg.norm(r))
    k = r / th
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    np.testing.assert_allclose(cal.R, np.eye(3) + math.sin(th) * kx + (1 - math.cos(th)) * kx @ kx, atol=1e-12)
    vga = load_stereo_calibration(path, image_size=(672, 376))  # chosen by the images' size
    assert vga.image_size == (672, 376) and vga.K_left[0, 0] == pytest.approx(264.215)
    assert load_zed_conf(path, resolution="vga").K_right[0, 2] == pytest.approx(337.675)


def _zed_without(line: str, new: str | None = None) -> str:
    return "\n".join(new if ln == line else ln for ln in ZED_CONF.splitlines() if ln != line or new) + "\n"


@pytest.mark.parametrize("text, kwargs, needle", [
    (ZED_CONF.replace("[RIGHT_CAM_HD]", "[RIGHT_CAM_XX]"), {}, "missing section [RIGHT_CAM_HD]"),
    (_zed_without("fx=528.43"), {}, "missing key 'fx' in [LEFT_CAM_HD]"),
    (_zed_without("Baseline=119.883"), {}, "missing key 'Baseline' in [STEREO]"),
    (_zed_without("CV_HD=0.00712"), {}, "missing key 'CV_HD' in [STEREO]"),
    (_zed_without("cx=645.79", "cx=nan"), {}, "[LEFT_CAM_HD] cx must be finite"),
    (_zed_without("Baseline=119.883", "Baseline=inf"), {}, "[STEREO] Baseline must be finite"),
    (_zed_without("k1=-0.0410725", "k1=abc"), {}, "k1 must be a number"),
    (ZED_CONF, {"image_size": (800, 600)}, "no ZED resolution is 800x600"),
    (ZED_CONF, {"resolution": "FHD"}, "missing section [LEFT_CAM_FHD]"),
    (ZED_CONF, {"resolution": "8K"}, "unknown ZED resolution '8K'"),
    ("fx=1\n[STEREO]\n", {}, "not a ZED calibration file"),
])
def test_zed_conf_refuses_bad_files(tmp_path, text, kwargs, needle):
    path = _write(tmp_path, "SN1.conf", text)
    with pytest.raises(CalibrationError) as exc:
        load_zed_conf(path, **kwargs)
    assert str(path) in str(exc.value) and needle in str(exc.value)


# -- the project's own file --------------------------------------------------------------------------------------
def _project_file(tmp_path: Path, K_left: np.ndarray | None = None, kind: str = "stereo") -> Path:
    K = np.array([[686.0, 0.0, 319.5], [0.0, 686.5, 239.5], [0.0, 0.0, 1.0]])
    rv = np.array([0.002, -0.004, 0.001])
    import cv2

    R, _ = cv2.Rodrigues(rv)
    T = np.array([-0.2, 0.001, -0.002])
    cams = {"left": CameraCalibration("left", "pinhole", 640, 480, K if K_left is None else K_left,
                                      np.array([-0.1, 0.02, 0.0, 0.0])),
            "right": CameraCalibration("right", "pinhole", 640, 480, K + np.array([[0, 0, 1.5], [0, 0, 0], [0, 0, 0]]),
                                       np.array([-0.09, 0.01, 0.001, 0.0]))}
    return write_calibration(tmp_path / "stereo.yaml",
                             CalibrationFile(kind, cams, StereoExtrinsics(R, T, np.eye(3), np.eye(3))))


def test_project_file_round_trip(tmp_path):
    cal = load_stereo_calibration(_project_file(tmp_path))
    assert cal.kind == "target-tracker" and cal.image_size == (640, 480)
    assert cal.K_right[0, 2] == 321.0 and cal.doffs_px == pytest.approx(1.5)
    np.testing.assert_array_equal(cal.dist_left, [-0.1, 0.02, 0.0, 0.0])
    np.testing.assert_array_equal(cal.T, [-0.2, 0.001, -0.002])
    assert cal.baseline_m == pytest.approx(math.sqrt(0.04 + 1e-6 + 4e-6))


def test_project_file_refused_with_its_name(tmp_path):
    bad = np.array([[np.nan, 0.0, 319.5], [0.0, 686.5, 239.5], [0.0, 0.0, 1.0]])
    path = _project_file(tmp_path, K_left=bad)
    with pytest.raises(CalibrationError, match="left camera matrix has a NaN") as exc:
        from_calibration_file(path)
    assert str(path) in str(exc.value)
    with pytest.raises(CalibrationError, match="kind is 'intrinsics', a stereo depth needs a 'stereo' calibration"):
        from_calibration_file(_project_file(tmp_path, kind="intrinsics"))


# -- choosing the reader -----------------------------------------------------------------------------------------
def test_reader_chosen_by_content_and_unknown_refused(tmp_path):
    assert load_stereo_calibration(_write(tmp_path, "zed.ini", ZED_CONF)).kind == "zed"
    assert load_stereo_calibration(_write(tmp_path, "motorcycle.calib", MOTORCYCLE_CALIB)).kind == "middlebury"
    with pytest.raises(CalibrationError, match="not a stereo calibration this program reads"):
        load_stereo_calibration(_write(tmp_path, "notes.txt", "hello\n"))
    with pytest.raises(CalibrationError, match="no such calibration file"):
        load_stereo_calibration(tmp_path / "missing.txt")
    binary = tmp_path / "image.txt"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\xff\xfe")
    with pytest.raises(CalibrationError, match="not a text file"):
        load_stereo_calibration(binary)
