"""Dense stereo depth per frame (``stereo_sgbm``: rectify, SGBM, depth through Q), with and without the WLS filter,
against ``cv2.StereoBM`` on the same rectified frames in the same run.

    python -m bench.bench_stereo_depth [--repeats 15] [--json FILE]

The frames are Middlebury's Motorcycle pair (scikit-image's ``stereo_motorcycle()``, 741x500) centre-cropped to
4:3 and 16:9 and resized to 640x480 and 1280x720 (scale 0.96 and 1.73), its calibration scaled with it, and the
disparity range too (64 px at the original size: 64 at 640x480, 112 at 1280x720). Each row also scores the depth
against the cropped ground truth: median relative error and share within 5 % over the pixels with ground truth
(a pixel without depth counts as a miss), and the valid fraction. StereoBM (block 15, OpenCV's usual) is timed
on the matcher alone, so its ratio flatters it by the remap and Q.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

import cv2
import numpy as np

from bench.results import median_ms, write_json
from perception.calibration.stereo_formats import StereoCalibration
from perception.depth.stereo_sgbm import StereoSgbmDepth
from perception.stereo_thermal import depth_from_disparity

F_PX, CX, CY, DOFFS_PX, BASELINE_M = 994.978, 311.193, 254.877, 31.086, 0.193001  # the docstring's calibration
SIZES = ((640, 480), (1280, 720))


def _frames(size: tuple[int, int]):
    """The Motorcycle pair (BGR), its ground-truth depth and the calibration at ``size``: centre-cropped to the
    size's aspect, then scaled alike in x and y (square pixels, so the pair still comes rectified and its
    rectification is the identity)."""
    from skimage.data import stereo_motorcycle

    left, right, disp = stereo_motorcycle()
    h0, w0 = disp.shape
    cw, ch = min(w0, round(h0 * size[0] / size[1])), min(h0, round(w0 * size[1] / size[0]))
    x0, y0 = (w0 - cw) // 2, (h0 - ch) // 2
    s = size[0] / cw

    def crop(img: np.ndarray, interpolation: int) -> np.ndarray:
        return cv2.resize(np.ascontiguousarray(img[y0:y0 + ch, x0:x0 + cw]), size, interpolation=interpolation)

    l_bgr, r_bgr = (crop(i[:, :, ::-1], cv2.INTER_AREA) for i in (left, right))
    truth = np.where(np.isfinite(disp), F_PX * BASELINE_M / np.where(np.isfinite(disp), disp + DOFFS_PX, 1.0), np.nan)
    truth = crop(truth.astype(np.float32), cv2.INTER_NEAREST)  # depth does not scale with the image

    def centre(c: float, origin: int) -> float:  # pixel centres at integers: x' = s (x - x0 + 0.5) - 0.5
        return s * (c - origin + 0.5) - 0.5

    k_l = np.array([[F_PX * s, 0, centre(CX, x0)], [0, F_PX * s, centre(CY, y0)], [0, 0, 1]])
    k_r = k_l.copy()
    k_r[0, 2] = centre(CX + DOFFS_PX, x0)
    cal = StereoCalibration(k_l, np.zeros(5), k_r, np.zeros(5), np.eye(3), np.array([-BASELINE_M, 0.0, 0.0]),
                            size[0], size[1], "motorcycle resized", "middlebury")
    return l_bgr, r_bgr, truth, cal, 16 * math.ceil(64 * s / 16)


def _scores(depth: np.ndarray, truth: np.ndarray) -> dict[str, float]:
    valid = np.isfinite(truth)
    with np.errstate(invalid="ignore"):
        rel = np.abs(depth[valid] - truth[valid]) / truth[valid]
    rel = np.where(np.isfinite(rel), rel, np.inf)
    return {"median_rel_error": float(np.median(rel)), "within_5pct": float(np.mean(rel <= 0.05)),
            "valid_fraction": float(np.mean(np.isfinite(depth)))}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--repeats", type=int, default=15)
    p.add_argument("--json", type=Path)
    args = p.parse_args(argv)
    print(f"stereo depth benchmark: Motorcycle resized, median of {args.repeats} runs, OpenCV {cv2.__version__}, "
          f"{cv2.getNumThreads()} threads, load average {os.getloadavg()[0]:.1f}")
    rows: dict[str, dict[str, float]] = {}
    for size in SIZES:
        left, right, truth, cal, ndisp = _frames(size)
        sgbm, wls = StereoSgbmDepth(cal, num_disparities=ndisp), StereoSgbmDepth(cal, num_disparities=ndisp, wls=True)
        bm = cv2.StereoBM_create(numDisparities=ndisp, blockSize=15)
        gl, gr = (cv2.cvtColor(i, cv2.COLOR_BGR2GRAY) for i in (left, right))
        rl, rr = sgbm.rectification.rectify(gl, gr)
        bm_raw = bm.compute(rl, rr)
        bm_disp = np.where(bm_raw >= 0, bm_raw.astype(np.float32) / 16.0, np.nan)
        bm_depth = depth_from_disparity(bm_disp, cal.K_left[0, 0], BASELINE_M, sgbm.rectification.doffs_px)
        bm_ms = median_ms(lambda m=bm, a=rl, b=rr: m.compute(a, b), args.repeats)
        row: dict[str, float] = {"num_disparities": ndisp, "stereo_bm_ms": bm_ms}
        for name, src in (("sgbm", sgbm), ("sgbm_wls", wls)):
            row[f"{name}_ms"] = median_ms(lambda s=src, a=left, b=right: s.compute(a, b), args.repeats)
            row[f"{name}_vs_stereo_bm"] = row[f"{name}_ms"] / bm_ms
            row.update({f"{name}_{k}": v for k, v in _scores(src.compute(left, right).depth_m, truth).items()})
        row.update({f"stereo_bm_{k}": v for k, v in _scores(bm_depth, truth).items()})
        key = f"{size[0]}x{size[1]}"
        rows[key] = row
        print(f"  {key} ({ndisp} disparities)")
        for name in ("stereo_bm", "sgbm", "sgbm_wls"):
            ratio = "baseline" if name == "stereo_bm" else f"{row[f'{name}_vs_stereo_bm']:.1f}x StereoBM"
            print(f"    {name:10s} {row[f'{name}_ms']:7.1f} ms ({ratio:>15s})   median error "
                  f"{100 * row[f'{name}_median_rel_error']:5.2f} %, within 5 %: "
                  f"{100 * row[f'{name}_within_5pct']:.1f} %, valid {100 * row[f'{name}_valid_fraction']:.1f} %")
    write_json(args.json, {"repeats": args.repeats, "opencv": cv2.__version__, "threads": cv2.getNumThreads(),
                           "load_average": os.getloadavg()[0], "sizes": rows})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
