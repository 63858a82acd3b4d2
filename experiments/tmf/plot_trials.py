"""One picture of ``experiment tmf --trials``: per range (and the occlusion) every trial's error per method,
the mean over trials and its 95 % interval, on a log axis (the errors span 0.5 to 100 mm)."""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np

from app.viz.plot_run import AA, COLOURS, _text, title_panel

METHOD_COLOURS = {  # BGR
    "stereo_features": (170, 150, 110), "stereo": (200, 90, 30),
    "od_fusion": (40, 150, 40), "average": (150, 150, 150), "map": (0, 120, 240),
    "weighted": (190, 40, 190), "weighted_eq6": (150, 110, 150),
}
LABELS = {"stereo_features": "paper", "stereo": "stereo", "od_fusion": "O-D", "average": "avg.", "map": "MAP",
          "weighted": "weighted", "weighted_eq6": "eq. 6"}
TICKS_MM = (0.05, 0.1, 0.2, 0.5, 1, 2, 5, 10, 20, 50, 100, 200, 500)
PANEL_W, PANEL_H, TOP, BOTTOM, LEFT = 340, 360, 40, 56, 52


def _panel(title: str, methods: tuple[str, ...], per_trial: list[dict[str, Any]], summary: dict[str, Any],
           lo_mm: float, hi_mm: float) -> np.ndarray:
    img = np.full((PANEL_H, PANEL_W, 3), COLOURS["background"], np.uint8)
    y0, y1 = TOP, PANEL_H - BOTTOM
    l0, l1 = math.log10(lo_mm), math.log10(hi_mm)

    def y_of(v: float) -> int:
        return int(round(y1 - (math.log10(min(max(v, lo_mm), hi_mm)) - l0) / (l1 - l0) * (y1 - y0)))

    for t in TICKS_MM:
        if lo_mm <= t <= hi_mm:
            y = y_of(t)
            cv2.line(img, (LEFT, y), (PANEL_W - 8, y), COLOURS["grid"], 1)
            _text(img, f"{t:g}", (LEFT - 6, y + 4), 0.4, anchor="right")
    cv2.line(img, (LEFT, y0), (LEFT, y1), COLOURS["axis"], 1)
    n_trials = summary.get("n_trials", 0)
    _text(img, f"{title} ({n_trials} trials)", (LEFT, 24), 0.5)
    step = (PANEL_W - LEFT - 16) / len(methods)
    for i, m in enumerate(methods):
        cx = int(LEFT + step * (i + 0.5))
        colour = METHOD_COLOURS[m]
        values = [t[f"{m}_mm"] for t in per_trial if t.get(f"{m}_mm") is not None]
        for j, v in enumerate(values):
            dx = int(round((j / max(len(values) - 1, 1) - 0.5) * step * 0.5))
            cv2.circle(img, (cx + dx, y_of(v)), 3, colour, 1, AA)
        mean, ci = summary.get(f"{m}_mm"), summary.get(f"{m}_ci95")
        if mean is not None and ci is not None:
            cv2.line(img, (cx, y_of(ci[0])), (cx, y_of(ci[1])), colour, 2, AA)
            cv2.line(img, (cx - int(step * 0.35), y_of(mean)), (cx + int(step * 0.35), y_of(mean)), colour, 3, AA)
            label = f"{mean:.2f}" if mean < 10.0 else f"{mean:.1f}"
            _text(img, label, (cx, y1 + 36), 0.42, colour, thickness=2 if m in ("map", "weighted") else 1,
                  anchor="centre")
        _text(img, LABELS[m], (cx, y1 + 18), 0.4, colour, anchor="centre")
    _text(img, "mm", (8, y0 - 8), 0.4)
    _text(img, "mean", (8, y1 + 36), 0.38)
    return img


def draw_trials(out: dict[str, Any]) -> np.ndarray:
    """The figure as a BGR image."""
    per_trial = out["trials"]["per_trial"]
    values = [v for t in per_trial for part in (*t["ranges"].values(), t["occlusion"])
              for k, v in part.items() if k.endswith("_mm") and v is not None and v > 0]
    lo, hi = min([*values, 1.0]), max([*values, 10.0])
    lo_mm = max([t for t in TICKS_MM if t <= lo], default=TICKS_MM[0])
    hi_mm = min([t for t in TICKS_MM if t >= hi], default=TICKS_MM[-1])
    panels = []
    for name in ("close", "medium", "long"):
        panels.append(_panel(f"{name} range", ("stereo_features", "stereo", "od_fusion", "average", "map"),
                             [t["ranges"][name] for t in per_trial], out["ranges"][name], lo_mm, hi_mm))
    panels.append(_panel("occlusion", ("stereo_features", "stereo", "od_fusion", "weighted", "weighted_eq6"),
                         [t["occlusion"] for t in per_trial],
                         out["occlusion"], lo_mm, hi_mm))
    body = np.hstack(panels)
    tr = out["trials"]
    title = (f"TMF over {tr['n']} drawn stances (turn ~ N(0, {tr['stance_sd_deg']:g} deg)): |distance error| per "
             "trial (circles), mean over trials (bar) and 95 % interval")
    goals = "goals on the means: " + ", ".join(f"{k}={'met' if v else 'MISSED'}" for k, v in out["goals"].items())
    foot = np.full((48, body.shape[1], 3), COLOURS["background"], np.uint8)
    _text(foot, goals, (LEFT, 19), 0.45)
    _text(foot, "paper: stereo from the paper's matched features (their median); stereo: the midpoint of the legs' "
          "axes (the features where two legs are not seen); O-D: O-D + perspective fusion", (LEFT, 40), 0.42)
    return np.vstack([title_panel(title, body.shape[1]), body, foot])


def write_trials_plot(out: dict[str, Any], path: str) -> None:
    img = draw_trials(out)
    try:
        ok = cv2.imwrite(str(path), img)
    except cv2.error:
        ok = False
    if not ok:
        raise OSError(f"could not write {path} (is the folder there, and is the suffix an image type?)")
