"""Stereo calibrations from the files real rigs come with, all read into one :class:`StereoCalibration`.

- Middlebury's ``calib.txt`` (``cam0=[f 0 cx; 0 f cy; 0 0 1]``, ``cam1=[...]``, ``doffs``, ``baseline`` in
  mm, ``width``, ``height``, ``ndisp``, ...): an already rectified pair whose principal points differ by
  ``doffs = cx1 - cx0`` pixels, so ``Z = f B / (d + doffs)``.
- A ZED camera's factory file ``SN<serial>.conf`` (INI): ``[LEFT_CAM_<RES>]`` / ``[RIGHT_CAM_<RES>]`` with
  ``fx fy cx cy k1 k2 p1 p2 k3`` per resolution, ``[STEREO]`` with ``Baseline`` (mm), ``TY``, ``TZ`` (mm; or
  ``TY_<RES>``, ``TZ_<RES>``) and the rotation ``RX_<RES> CV_<RES> RZ_<RES>`` (a Rodrigues vector, radians). As
  Stereolabs' own OpenCV sample reads it: ``R = Rodrigues(RX, CV, RZ)``, ``T = -(Baseline, TY, TZ)``.
- The project's own stereo file (``target-tracker calibrate stereo``;
  :func:`perception.calibration.calibration_file.load_calibration`).

``StereoCalibration`` follows ``cv2.stereoCalibrate``: ``X_right = R X_left + T``, T in metres, so it goes
straight into ``cv2.stereoRectify``. A missing or malformed key, or a NaN or infinite value, raises
:class:`~perception.calibration.CalibrationError` naming the file and the key, never an error from inside the
parser or OpenCV.
"""

from __future__ import annotations

import configparser
import math
import re
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from perception.calibration import CalibrationError

# ZED resolutions (one eye's image): the section suffix of SN<serial>.conf for each size
ZED_RESOLUTIONS: dict[str, tuple[int, int]] = {
    "2K": (2208, 1242), "FHD": (1920, 1080), "FHD1200": (1920, 1200), "HD": (1280, 720), "HD1200": (1920, 1200),
    "SVGA": (960, 600), "VGA": (672, 376), "4K": (3840, 2160),
}
DOFFS_TOLERANCE_PX = 0.01  # Middlebury writes 3 decimals: doffs and cx1 - cx0 agree to rounding
ROTATION_TOLERANCE = 1e-6  # |R^T R - I|


@dataclass(frozen=True)
class StereoCalibration:
    """Both cameras of a stereo pair: intrinsics, distortion (OpenCV order k1 k2 p1 p2 [k3]), ``X_right = R X_left
    + T`` (metres) and the image size every matrix refers to. ``ndisp`` is the file's bound on the disparity range
    where it gives one (Middlebury), else None."""

    K_left: np.ndarray
    dist_left: np.ndarray
    K_right: np.ndarray
    dist_right: np.ndarray
    R: np.ndarray
    T: np.ndarray
    width: int
    height: int
    source: str = ""  # the file it was read from
    kind: str = ""  # "middlebury" | "zed" | "target-tracker"
    ndisp: int | None = None

    @property
    def image_size(self) -> tuple[int, int]:
        """(width, height), as OpenCV takes it."""
        return self.width, self.height

    @property
    def baseline_m(self) -> float:
        return float(np.linalg.norm(self.T))

    @property
    def doffs_px(self) -> float:
        """Principal-point offset of the raw pair, ``cx_right - cx_left`` (Middlebury's ``doffs``)."""
        return float(self.K_right[0, 2] - self.K_left[0, 2])


def check_stereo_calibration(cal: StereoCalibration, where: str) -> StereoCalibration:
    """Refuse what would make rectification or depth meaningless (NaN, inf, a non-rotation, a zero baseline),
    naming ``where`` (the file) and the field."""
    def need(ok: bool, msg: str) -> None:
        if not ok:
            raise CalibrationError(f"{where}: {msg}")

    need(isinstance(cal.width, int) and isinstance(cal.height, int) and cal.width > 0 and cal.height > 0,
         f"image size must be positive integers, got {cal.width}x{cal.height}")
    for side in ("left", "right"):
        K, dist = getattr(cal, f"K_{side}"), getattr(cal, f"dist_{side}")
        need(K.shape == (3, 3), f"{side} camera matrix must be 3x3, got shape {K.shape}")
        need(bool(np.all(np.isfinite(K))), f"{side} camera matrix has a NaN or infinite value: {K.tolist()}")
        need(K[0, 0] > 0 and K[1, 1] > 0, f"{side} focal lengths must be > 0, got fx={K[0, 0]}, fy={K[1, 1]}")
        need(bool(np.allclose(K[2], (0.0, 0.0, 1.0)) and K[1, 0] == 0.0),
             f"{side} camera matrix's last row must be 0 0 1, got {K[2].tolist()}")
        need(dist.ndim == 1 and dist.size in (4, 5, 8, 12, 14),
             f"{side} distortion must have 4, 5, 8, 12 or 14 coefficients, got {dist.size}")
        need(bool(np.all(np.isfinite(dist))), f"{side} distortion has a NaN or infinite value: {dist.tolist()}")
    need(cal.R.shape == (3, 3) and bool(np.all(np.isfinite(cal.R))), f"R must be a finite 3x3 matrix: {cal.R.tolist()}")
    need(float(np.max(np.abs(cal.R.T @ cal.R - np.eye(3)))) < ROTATION_TOLERANCE and np.linalg.det(cal.R) > 0,
         "R is not a rotation matrix")
    need(cal.T.shape == (3,) and bool(np.all(np.isfinite(cal.T))), f"T must be 3 finite numbers: {cal.T.tolist()}")
    need(cal.baseline_m > 0, "the baseline is zero")
    return cal


# --------------------------------------------------------------------------------------------- Middlebury
_MATRIX = re.compile(r"^\[(.*)\]$")


def _float(text: str, key: str, where: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise CalibrationError(f"{where}: {key} must be a number, got {text!r}") from None
    if not math.isfinite(v):
        raise CalibrationError(f"{where}: {key} must be finite, got {text!r}")
    return v


def _int(text: str, key: str, where: str) -> int:
    v = _float(text, key, where)
    if v != int(v) or v <= 0:
        raise CalibrationError(f"{where}: {key} must be a positive integer, got {text!r}")
    return int(v)


def _matrix3(text: str, key: str, where: str) -> np.ndarray:
    m = _MATRIX.match(text.strip())
    rows = [r.split() for r in m.group(1).split(";")] if m else []
    if len(rows) != 3 or any(len(r) != 3 for r in rows):
        raise CalibrationError(f"{where}: {key} must be a 3x3 matrix '[a b c; d e f; g h i]', got {text!r}")
    return np.array([[_float(v, key, where) for v in r] for r in rows], np.float64)


def load_middlebury(path: str | Path) -> StereoCalibration:
    """Read a Middlebury ``calib.txt``: a rectified pair (R = I, T = (-baseline, 0, 0), no distortion)."""
    path = Path(path)
    text = _read_text(path)
    values: dict[str, str] = {}
    for n, line in enumerate(text.splitlines(), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        key, sep, value = line.partition("=")
        if not sep or not key.strip():
            raise CalibrationError(f"{path}: line {n} is not key=value: {line.strip()!r}")
        values[key.strip()] = value.strip()
    for key in ("cam0", "cam1", "baseline", "width", "height"):
        if key not in values:
            raise CalibrationError(f"{path}: missing key {key!r}")
    k0, k1 = _matrix3(values["cam0"], "cam0", str(path)), _matrix3(values["cam1"], "cam1", str(path))
    baseline_mm = _float(values["baseline"], "baseline", str(path))
    if baseline_mm <= 0:
        raise CalibrationError(f"{path}: baseline must be > 0 mm, got {baseline_mm}")
    if "doffs" in values:
        doffs = _float(values["doffs"], "doffs", str(path))
        if abs(doffs - (k1[0, 2] - k0[0, 2])) > DOFFS_TOLERANCE_PX:
            raise CalibrationError(f"{path}: doffs {doffs} disagrees with cam1's cx - cam0's cx "
                                   f"({k1[0, 2] - k0[0, 2]:.4f})")
    if abs(k0[1, 2] - k1[1, 2]) > DOFFS_TOLERANCE_PX or abs(k0[1, 1] - k1[1, 1]) > DOFFS_TOLERANCE_PX:
        raise CalibrationError(f"{path}: cam0 and cam1 must share fy and cy (a rectified pair)")
    ndisp = _int(values["ndisp"], "ndisp", str(path)) if "ndisp" in values else None
    cal = StereoCalibration(k0, np.zeros(5), k1, np.zeros(5), np.eye(3), np.array([-baseline_mm / 1000.0, 0.0, 0.0]),
                            _int(values["width"], "width", str(path)), _int(values["height"], "height", str(path)),
                            str(path), "middlebury", ndisp)
    return check_stereo_calibration(cal, str(path))


# --------------------------------------------------------------------------------------------------- ZED
def zed_resolution_problem(width: int, height: int) -> str:
    sizes = ", ".join(f"{n} {w}x{h}" for n, (w, h) in ZED_RESOLUTIONS.items())
    return f"no ZED resolution is {width}x{height} per eye (known: {sizes})"


def load_zed_conf(path: str | Path, resolution: str | None = None,
                  image_size: tuple[int, int] | None = None) -> StereoCalibration:
    """Read a ZED ``SN<serial>.conf`` for one resolution: ``resolution`` ("HD", "FHD", ...), or the one whose
    size is ``image_size`` (one eye's width, height), or HD when neither is given."""
    path = Path(path)
    parser = configparser.ConfigParser(interpolation=None)  # option names are case-insensitive, sections are not
    try:
        parser.read_string(_read_text(path), source=str(path))
    except configparser.Error as exc:
        raise CalibrationError(f"{path}: not a ZED calibration file ({exc.message.splitlines()[0]})") from None
    sections = {s.upper(): s for s in parser.sections()}
    if resolution is None and image_size is not None:  # two names share 1920x1200: take the one the file has
        fits = [n for n, size in ZED_RESOLUTIONS.items() if size == tuple(image_size)]
        if not fits:
            raise CalibrationError(f"{path}: {zed_resolution_problem(*image_size)}")
        resolution = next((n for n in fits if f"LEFT_CAM_{n}" in sections), fits[0])
    res = (resolution or "HD").upper()
    if res not in ZED_RESOLUTIONS:
        raise CalibrationError(f"{path}: unknown ZED resolution {resolution!r} (known: {', '.join(ZED_RESOLUTIONS)})")

    def section(name: str) -> configparser.SectionProxy:
        if name not in sections:
            have = ", ".join(parser.sections()) or "none"
            raise CalibrationError(f"{path}: missing section [{name}] (sections: {have})")
        return parser[sections[name]]

    def value(sec: configparser.SectionProxy, key: str, default: float | None = None) -> float:
        if key not in sec:
            if default is None:
                raise CalibrationError(f"{path}: missing key {key!r} in [{sec.name}]")
            return default
        return _float(sec[key], f"[{sec.name}] {key}", str(path))

    def camera(side: str) -> tuple[np.ndarray, np.ndarray]:
        sec = section(f"{side}_CAM_{res}")
        fx, fy, cx, cy = (value(sec, k) for k in ("fx", "fy", "cx", "cy"))
        dist = np.array([value(sec, k, 0.0 if k == "k3" else None) for k in ("k1", "k2", "p1", "p2", "k3")])
        return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]), dist

    k_l, d_l = camera("LEFT")
    k_r, d_r = camera("RIGHT")
    st = section("STEREO")
    ty = value(st, f"TY_{res}", value(st, "TY", 0.0))  # keys as the files spell them (configparser ignores case)
    tz = value(st, f"TZ_{res}", value(st, "TZ", 0.0))
    t = -np.array([value(st, "Baseline"), ty, tz]) / 1000.0
    rvec = np.array([value(st, f"RX_{res}"), value(st, f"CV_{res}"), value(st, f"RZ_{res}")], np.float64)
    r, _ = cv2.Rodrigues(rvec)
    w, h = ZED_RESOLUTIONS[res]
    return check_stereo_calibration(StereoCalibration(k_l, d_l, k_r, d_r, r, t, w, h, str(path), "zed"), str(path))


# ------------------------------------------------------------------------------------------ project's own
def from_calibration_file(path: str | Path) -> StereoCalibration:
    """The project's stereo calibration file (``kind: stereo``, cameras ``left`` and ``right``)."""
    from perception.calibration.calibration_file import load_calibration

    path = Path(path)
    cal = load_calibration(path)
    if cal.kind != "stereo" or cal.stereo is None:
        raise CalibrationError(f"{path}: kind is {cal.kind!r}, a stereo depth needs a 'stereo' calibration")
    left, right = cal.camera("left"), cal.camera("right")
    for c in (left, right):
        if c.model != "pinhole":
            raise CalibrationError(f"{path}: cameras.{c.name}.model is {c.model!r}; stereo depth needs pinhole")
    if (left.width, left.height) != (right.width, right.height):
        raise CalibrationError(f"{path}: cameras left ({left.width}x{left.height}) and right "
                               f"({right.width}x{right.height}) differ in image size")
    out = StereoCalibration(left.K, left.dist.reshape(-1), right.K, right.dist.reshape(-1), cal.stereo.R,
                            cal.stereo.T.reshape(-1), int(left.width), int(left.height), str(path), "target-tracker")
    return check_stereo_calibration(out, str(path))


# ------------------------------------------------------------------------------------------------ any one
def load_stereo_calibration(path: str | Path, image_size: tuple[int, int] | None = None) -> StereoCalibration:
    """Read any of the three formats, told apart by name and content: ``.yaml``/``.yml``/``.json`` the project's,
    an INI with ``[STEREO]`` (or ``.conf``) a ZED file (at ``image_size``'s resolution when given), a file of
    ``key=value`` lines with Middlebury's keys (``cam0``, ``cam1``, ``doffs``, ``baseline``) Middlebury's."""
    path = Path(path)
    if path.suffix.lower() in (".yaml", ".yml", ".json"):
        return from_calibration_file(path)
    text = _read_text(path)
    if path.suffix.lower() == ".conf" or re.search(r"^\s*\[STEREO\]", text, re.MULTILINE | re.IGNORECASE):
        return load_zed_conf(path, image_size=image_size)
    if re.search(r"^\s*(cam0|cam1|doffs|baseline)\s*=", text, re.MULTILINE):
        return load_middlebury(path)
    raise CalibrationError(f"{path}: not a stereo calibration this program reads (a target-tracker .yaml/.json, "
                           "a ZED SN<serial>.conf or a Middlebury calib.txt)")


def _read_text(path: Path) -> str:
    if not path.is_file():
        raise CalibrationError(f"{path}: no such calibration file")
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise CalibrationError(f"{path}: not a text file (a calibration file is text)") from None
    except OSError as exc:
        raise CalibrationError(f"{path}: cannot read ({exc.strerror or exc})") from None
