"""The rich map as one picture an operator reads at a glance (OpenCV, no matplotlib).

From top to bottom: a title line; the map (north up: +y is up, +x right), with free space light,
unexplored space grey hatched, walls black, the surfaces' highest temperatures as a colour overlay
(cooler than ``show_from_c`` left uncoloured so that hot things stand out, hot spots with a halo),
the robot's path in blue from a start circle to an end arrowhead, objects as labelled markers
(person: green circle, robot: blue square, hot spot: red triangle with its temperature, the
target's last known position: magenta cross); then the legend row: marker key, the temperature
colour bar and a scale bar.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np

from perception.mapping.grid import FREE, OCCUPIED, OccupancyGrid
from perception.mapping.objects import TARGET_LAST_KNOWN, ObjectsLayer
from perception.mapping.temperature import TemperatureLayer

FONT = cv2.FONT_HERSHEY_SIMPLEX
AA = cv2.LINE_AA
BG = (255, 255, 255)
FREE_BGR, UNKNOWN_BGR, WALL_BGR, TEXT = (250, 250, 250), (200, 200, 200), (25, 25, 25), (30, 30, 30)
PATH_BGR = (200, 110, 20)
MARKERS = {"person": (40, 160, 40), "robot": (200, 90, 30), "hot_spot": (30, 30, 220),
           TARGET_LAST_KNOWN: (190, 40, 190)}
LABEL_NAMES = {"person": "person", "robot": "robot", "hot_spot": "hot spot", TARGET_LAST_KNOWN: "target last seen"}


def _colour_of(t: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """BGR colours (N, 3) of temperatures on the inferno colour map over [lo, hi]."""
    idx = np.clip(np.rint((np.asarray(t, dtype=np.float64) - lo) / (hi - lo) * 255), 0, 255).astype(np.uint8)
    return cv2.applyColorMap(idx.reshape(-1, 1), cv2.COLORMAP_INFERNO).reshape(-1, 3)


def render_overview(grid: OccupancyGrid, temperature: TemperatureLayer | None, objects: ObjectsLayer | None,
                    path: Sequence[Sequence[float]] = (), title: str = "", px_per_cell: int | None = None,
                    temp_range_c: tuple[float, float] = (20.0, 80.0), show_from_c: float = 26.0,
                    hot_c: float = 45.0, max_width_px: int = 1400, min_count: int = 1) -> np.ndarray:
    rows, cols = grid.shape
    k = px_per_cell or max(1, min(6, max_width_px // cols))
    cls = grid.classes()
    base = np.empty((rows, cols, 3), np.uint8)
    base[:] = UNKNOWN_BGR
    base[cls == FREE] = FREE_BGR
    # hatch unexplored space so that it does not read as a grey floor
    hatch = ((np.add.outer(np.arange(rows), np.arange(cols)) % 8) == 0) & (cls != FREE) & (cls != OCCUPIED)
    base[hatch] = (185, 185, 185)
    base[cls == OCCUPIED] = WALL_BGR
    lo, hi = temp_range_c
    halo = np.zeros((rows, cols), np.uint8)
    if temperature is not None:
        t = temperature.highest
        warm = np.isfinite(t) & (np.nan_to_num(t, nan=-1e9) >= show_from_c)
        if warm.any():
            base[warm] = _colour_of(t[warm], lo, hi)
            for spot in temperature.hot_spots(hot_c, min_cells=3):  # a halo round each group of hot cells
                c = grid.to_cell(spot.xy)
                cv2.circle(halo, (int(c[0]), int(c[1])), max(3, int(round(0.6 / grid.resolution))), 1, -1)
    img = cv2.resize(base[::-1], (cols * k, rows * k), interpolation=cv2.INTER_NEAREST)
    if halo.any():
        ring = cv2.resize(np.ascontiguousarray(halo[::-1]), (cols * k, rows * k), interpolation=cv2.INTER_NEAREST)
        edge = cv2.morphologyEx(ring, cv2.MORPH_GRADIENT, np.ones((3, 3), np.uint8)) > 0
        img[edge] = MARKERS["hot_spot"]

    def px(xy) -> tuple[int, int]:
        c = grid.to_cell_f(np.asarray(xy, dtype=np.float64))
        return int(round(c[0] * k)), int(round((rows - c[1]) * k))

    if len(path) >= 2:
        pts = np.array([px(p) for p in path], np.int32).reshape(-1, 1, 2)
        cv2.polylines(img, [pts], False, PATH_BGR, max(1, k // 2), AA)
        cv2.circle(img, tuple(pts[0, 0]), 3 * k, PATH_BGR, max(1, k // 2), AA)
        a, b = pts[max(0, len(pts) - 8), 0], pts[-1, 0]
        if np.any(a != b):
            cv2.arrowedLine(img, tuple(int(v) for v in a), tuple(int(v) for v in b), PATH_BGR, max(1, k // 2), AA,
                            tipLength=0.6)
    if objects is not None:
        for o in sorted(objects.objects, key=lambda o: o.id):
            if o.key is None and o.count < min_count:
                continue
            _marker(img, px(o.xy), o.label, 3 * k + 2)
            text = LABEL_NAMES.get(o.label, o.label)
            if o.label == "hot_spot" and o.temperature_c is not None:
                text = f"hot {o.temperature_c:.0f} C"
            elif o.key is None:
                text = f"{text} {o.confidence:.2f}"
            _label(img, text, (px(o.xy)[0] + 3 * k + 5, px(o.xy)[1] - 3 * k))
    width = max(img.shape[1], 760)
    parts = [_title(title, width)] if title else []
    parts += [_pad(img, width), _legend(width, grid.resolution / k, temp_range_c, show_from_c)]
    return np.vstack(parts)


def _pad(img: np.ndarray, width: int) -> np.ndarray:
    if img.shape[1] >= width:
        return img
    out = np.full((img.shape[0], width, 3), BG, np.uint8)
    out[:, :img.shape[1]] = img
    return out


def _marker(img: np.ndarray, p: tuple[int, int], label: str, r: int) -> None:
    colour = MARKERS.get(label, (120, 120, 120))
    x, y = p
    if label == "person":
        cv2.circle(img, p, r, colour, -1, AA)
        cv2.circle(img, p, r, (255, 255, 255), 1, AA)
    elif label == "robot":
        cv2.rectangle(img, (x - r, y - r), (x + r, y + r), colour, -1)
        cv2.rectangle(img, (x - r, y - r), (x + r, y + r), (255, 255, 255), 1)
    elif label == "hot_spot":
        tri = np.array([[x, y - r - 2], [x - r - 1, y + r], [x + r + 1, y + r]], np.int32)
        cv2.fillPoly(img, [tri], colour, AA)
        cv2.polylines(img, [tri], True, (255, 255, 255), 1, AA)
    else:
        cv2.drawMarker(img, p, colour, cv2.MARKER_TILTED_CROSS, 2 * r + 4, 3, AA)


def _label(img: np.ndarray, text: str, org: tuple[int, int], scale: float = 0.45) -> None:
    (w, h), base = cv2.getTextSize(text, FONT, scale, 1)
    x = int(min(max(org[0], 2), img.shape[1] - w - 4))
    y = int(min(max(org[1], h + 4), img.shape[0] - base - 2))
    cv2.rectangle(img, (x - 2, y - h - 3), (x + w + 2, y + base), (255, 255, 255), -1)
    cv2.putText(img, text, (x, y), FONT, scale, TEXT, 1, AA)


def _title(text: str, width: int) -> np.ndarray:
    band = np.full((32, width, 3), BG, np.uint8)
    cv2.putText(band, text, (8, 22), FONT, 0.55, TEXT, 1, AA)
    return band


def _legend(width: int, m_per_px: float, temp_range_c: tuple[float, float], show_from_c: float) -> np.ndarray:
    band = np.full((70, width, 3), BG, np.uint8)
    x = 10
    for label in ("person", "robot", "hot_spot", TARGET_LAST_KNOWN):
        _marker(band, (x + 8, 22), label, 7)
        cv2.putText(band, LABEL_NAMES[label], (x + 22, 27), FONT, 0.45, TEXT, 1, AA)
        x += 34 + cv2.getTextSize(LABEL_NAMES[label], FONT, 0.45, 1)[0][0]
    cv2.line(band, (x, 22), (x + 24, 22), PATH_BGR, 2, AA)
    cv2.putText(band, "path", (x + 30, 27), FONT, 0.45, TEXT, 1, AA)
    x += 80
    for colour, name in ((WALL_BGR, "wall"), (FREE_BGR, "free"), (UNKNOWN_BGR, "unexplored")):
        cv2.rectangle(band, (x, 14), (x + 16, 30), colour, -1)
        cv2.rectangle(band, (x, 14), (x + 16, 30), (120, 120, 120), 1)
        cv2.putText(band, name, (x + 22, 27), FONT, 0.45, TEXT, 1, AA)
        x += 30 + cv2.getTextSize(name, FONT, 0.45, 1)[0][0]
    # temperature colour bar
    lo, hi = temp_range_c
    x0, w = 10, 260
    bar = _colour_of(np.linspace(lo, hi, w), lo, hi).reshape(1, w, 3)
    band[44:56, x0:x0 + w] = np.repeat(bar, 12, axis=0)
    cut = int(round((show_from_c - lo) / (hi - lo) * w))
    if 0 < cut < w:
        band[44:56, x0:x0 + cut] = (band[44:56, x0:x0 + cut].astype(np.float32) * 0.35 + 255 * 0.65).astype(np.uint8)
    for tc in np.arange(math.ceil(lo / 10) * 10, hi + 1e-6, 10):
        xx = x0 + int(round((tc - lo) / (hi - lo) * (w - 1)))
        cv2.line(band, (xx, 56), (xx, 60), TEXT, 1)
        cv2.putText(band, f"{tc:.0f}", (xx - 8, 69), FONT, 0.35, TEXT, 1, AA)
    cv2.putText(band, "surface temperature, degC (highest seen)", (x0 + w + 10, 55), FONT, 0.45, TEXT, 1, AA)
    # scale bar
    metres = next(m for m in (0.5, 1, 2, 5, 10, 20) if m / m_per_px >= 60)
    length = int(round(metres / m_per_px))
    xs = band.shape[1] - length - 70
    cv2.line(band, (xs, 52), (xs + length, 52), TEXT, 3)
    for xx in (xs, xs + length):
        cv2.line(band, (xx, 46), (xx, 58), TEXT, 1)
    cv2.putText(band, f"{metres:g} m", (xs + length + 8, 57), FONT, 0.45, TEXT, 1, AA)
    return band
