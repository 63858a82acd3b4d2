"""``target-tracker stereo-depth``: one stereo pair to a depth map, so users can check their calibration.

    target-tracker stereo-depth --left L --right R --calibration FILE --out depth.npy [--png depth.png] [--json]
                                [--wls] [--num-disparities N] [--block-size B] [--mode 3way|sgbm|hh|hh4]

``--calibration`` is a Middlebury ``calib.txt``, a ZED ``SN<serial>.conf`` (the resolution is the images')
or the project's own stereo file (:mod:`perception.calibration.stereo_formats`). The depth map
(:mod:`perception.depth.stereo_sgbm`) is written as ``.npy``: float32 metres of z-depth per pixel of the
rectified left image, NaN where invalid. ``--png`` adds a colour-mapped picture (near warm, far cold, invalid
black). ``--json`` prints ``valid_fraction``, ``median_m`` and ``ms`` (rectify, match and depth of the frame).
An unreadable image or calibration, or images that do not fit it, give one line and exit status 2.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

from app import strict_json
from perception.calibration import CalibrationError
from perception.calibration.stereo_formats import load_stereo_calibration
from perception.depth import DepthError
from perception.depth.stereo_sgbm import MODES, StereoSgbmDepth


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--left", type=Path, required=True, help="left image (any format cv2.imread reads)")
    p.add_argument("--right", type=Path, required=True, help="right image")
    p.add_argument("--calibration", type=Path, required=True,
                   help="Middlebury calib.txt, ZED SN<serial>.conf or target-tracker stereo .yaml/.json")
    p.add_argument("--out", type=Path, required=True, help="depth map, .npy (float32 metres, NaN invalid)")
    p.add_argument("--png", type=Path, help="also a colour-mapped depth picture (invalid black)")
    p.add_argument("--json", action="store_true", help="print valid_fraction, median_m and ms as JSON")
    p.add_argument("--wls", action="store_true", help="smooth with cv2.ximgproc's WLS filter")
    p.add_argument("--num-disparities", type=int, default=64, help="SGBM numDisparities, a multiple of 16")
    p.add_argument("--block-size", type=int, default=5, help="SGBM blockSize, odd")
    p.add_argument("--mode", choices=sorted(MODES), default="3way", help="SGBM mode")


def _image(path: Path, which: str) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_COLOR) if path.is_file() else None
    if img is None:
        raise DepthError(f"{path}: cannot read the {which} image")
    return img


def depth_picture(depth_m: np.ndarray) -> np.ndarray:
    """BGR picture of a depth map: inverse depth between its 2nd and 98th percentiles through TURBO (near warm,
    far cold; inverse depth spreads the near range, where a robot acts), invalid pixels black."""
    valid = np.isfinite(depth_m) & (depth_m > 0)
    out = np.zeros((*depth_m.shape, 3), np.uint8)
    if not valid.any():
        return out
    inv = 1.0 / depth_m[valid]
    lo, hi = np.percentile(inv, (2.0, 98.0))
    scaled = np.clip((inv - lo) / max(hi - lo, 1e-12), 0.0, 1.0)
    levels = np.zeros(depth_m.shape, np.uint8)
    levels[valid] = np.round(scaled * 255.0).astype(np.uint8)
    out[valid] = cv2.applyColorMap(levels, cv2.COLORMAP_TURBO)[valid]
    return out


def run(args: argparse.Namespace) -> int:
    try:
        left, right = _image(args.left, "left"), _image(args.right, "right")
        if left.shape != right.shape:
            raise DepthError(f"{args.left} is {left.shape[1]}x{left.shape[0]} but {args.right} is "
                             f"{right.shape[1]}x{right.shape[0]}")
        cal = load_stereo_calibration(args.calibration, image_size=(left.shape[1], left.shape[0]))
        source = StereoSgbmDepth(cal, num_disparities=args.num_disparities, block_size=args.block_size,
                                 mode=args.mode, wls=args.wls)
        result = source.compute(left, right)
        if args.out.suffix.lower() != ".npy":
            raise DepthError(f"{args.out}: the depth map is written as .npy")
        args.out.parent.mkdir(parents=True, exist_ok=True)
        np.save(args.out, result.depth_m)
        if args.png is not None:
            args.png.parent.mkdir(parents=True, exist_ok=True)
            if not cv2.imwrite(str(args.png), depth_picture(result.depth_m)):
                raise DepthError(f"{args.png}: cannot write the picture (an image suffix such as .png?)")
    except (CalibrationError, DepthError) as exc:
        print(f"stereo-depth: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"stereo-depth: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    valid = result.depth_m[np.isfinite(result.depth_m)]
    median = float(np.median(valid)) if valid.size else None
    rect = source.rectification
    summary = {"valid_fraction": round(result.valid_fraction, 4),
               "median_m": None if median is None else round(median, 4), "ms": round(result.ms, 1),
               "width": int(left.shape[1]), "height": int(left.shape[0]),
               "calibration": cal.kind, "f_px": round(rect.f_px, 3), "baseline_m": round(rect.baseline_m, 6),
               "doffs_px": round(rect.doffs_px, 3), "out": str(args.out)}
    if args.json:
        print(strict_json.dumps(summary))
    else:
        med = "no valid pixel" if median is None else f"median {median:.3f} m"
        print(f"{args.out}: {left.shape[1]}x{left.shape[0]} depth, {100 * result.valid_fraction:.1f} % valid, {med}, "
              f"{result.ms:.0f} ms ({cal.kind} calibration, f {rect.f_px:.1f} px, baseline {rect.baseline_m:.4f} m, "
              f"doffs {rect.doffs_px:.2f} px)")
    return 0
