"""One picture of a run, drawn with OpenCV from the trace and the scenario (no viewer, no matplotlib).

From top to bottom: a title line; the room from above (walls, obstacles, a metre grid and scale bar,
the target's true path, the estimated path, the robot's path, start and end markers, where the
robot lost the target and where it got it back); the legend; the estimate's error against time;
a band of the robot's mode against time with its legend. The error plot and the mode band share
one time axis.

"Lost" is the first tick without the target's box after a tick with it; "reacquired" is the first
tick with a box again after the status went ``coasting`` or ``lost``: the events the report's
``reacquisitions`` counts. Both are marked where the target truly was (its estimate where the
trace has no ground truth).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np

from perception.target_state import UNSEEN_STATES
from sim_fixtures.scenario import Obstacle, Scenario

FONT = cv2.FONT_HERSHEY_SIMPLEX
AA = cv2.LINE_AA
# BGR
COLOURS = {
    "background": (255, 255, 255), "floor": (242, 246, 247), "grid": (222, 222, 222), "wall": (60, 60, 60),
    "text": (30, 30, 30), "axis": (90, 90, 90), "obstacle": (150, 150, 150),
    "target": (40, 150, 40), "estimate": (0, 140, 255), "robot": (200, 90, 30), "others": (175, 175, 175),
    "lost": (30, 30, 220), "reacquired": (190, 40, 190), "error": (0, 110, 230),
}
MODE_COLOURS = {  # BGR, in the order of the legend
    "detecting": (190, 190, 190), "tracking": (80, 175, 60), "approaching": (170, 190, 40),
    "reacquiring": (40, 200, 230), "avoiding": (180, 80, 160), "going_to_last_known": (30, 140, 245),
    "searching": (210, 150, 60), "lost": (40, 40, 210), "stopped": (40, 40, 40),
    "following_fleet": (120, 200, 120), "observing": (200, 200, 120), "giving_way": (150, 220, 90),
}
MARGIN_L, MARGIN_R = 56, 24


@dataclass
class Events:
    lost: list[int]  # line indices
    reacquired: list[int]


def events(lines: Sequence[dict[str, Any]]) -> Events:
    """Where the robot lost the target's box and where it got it back after a coasting/lost spell."""
    lost, back = [], []
    had, gone = False, False
    for i, ln in enumerate(lines):
        has = ln.get("target_box") is not None
        if had and not has:
            lost.append(i)
        if not has and ln.get("target_status") in UNSEEN_STATES:
            gone = True
        if has and gone:
            back.append(i)
            gone = False
        had = has
    return Events(lost, back)


def error_m(line: dict[str, Any]) -> float | None:
    est, gt = line.get("target_est"), line.get("target_gt")
    return None if est is None or gt is None else math.dist(est, gt)


def nice_step(span: float, n: int = 6) -> float:
    """A 1-2-5 step giving about ``n`` intervals over ``span``."""
    if span <= 0 or not math.isfinite(span):
        return 1.0
    raw = span / n
    mag = 10 ** math.floor(math.log10(raw))
    return next(m * mag for m in (1, 2, 5, 10) if m * mag >= raw)


def _fmt(v: float, step: float) -> str:
    decimals = max(0, -math.floor(math.log10(step))) if step < 1 else 0
    return f"{v:.{decimals}f}"


def _text(img: np.ndarray, text: str, org: tuple[int, int], scale: float = 0.45, colour=COLOURS["text"],
          thickness: int = 1, anchor: str = "left") -> None:
    (w, h), _ = cv2.getTextSize(text, FONT, scale, thickness)
    x, y = org
    if anchor == "centre":
        x -= w // 2
    elif anchor == "right":
        x -= w
    cv2.putText(img, text, (int(x), int(y)), FONT, scale, colour, thickness, AA)


class WorldView:
    """Metres to pixels for the top view: x to the right, y up, the room [0, sx] x [0, sy]."""

    def __init__(self, size_m: tuple[float, float], width: int) -> None:
        self.sx, self.sy = float(size_m[0]), float(size_m[1])
        self.top, self.bottom = 26, 36
        avail = width - MARGIN_L - MARGIN_R
        self.scale = min(avail / self.sx, 0.7 * width / self.sy)
        self.left = MARGIN_L + (avail - self.sx * self.scale) / 2  # a tall room is centred
        self.height = self.top + int(round(self.sy * self.scale)) + self.bottom

    def px(self, x: float, y: float) -> tuple[int, int]:
        return (int(round(self.left + x * self.scale)), int(round(self.top + (self.sy - y) * self.scale)))

    def pts(self, xy: Sequence[Sequence[float]]) -> np.ndarray:
        return np.array([self.px(p[0], p[1]) for p in xy], np.int32).reshape(-1, 1, 2)


def _obstacle(img: np.ndarray, view: WorldView, ob: Obstacle) -> None:
    fill = tuple(int(c) for c in reversed(ob.color)) if ob.color else COLOURS["obstacle"]
    edge = tuple(int(c * 0.6) for c in fill)
    cx, cy = ob.center_m
    if ob.kind == "cylinder":
        r = max(1, int(round(ob.size_m[0] * view.scale)))
        cv2.circle(img, view.px(cx, cy), r, fill, -1, AA)
        cv2.circle(img, view.px(cx, cy), r, edge, 1, AA)
    else:
        corners = cv2.boxPoints(((cx, cy), (ob.size_m[0], ob.size_m[1]), ob.yaw_deg))
        poly = view.pts(corners)
        cv2.fillPoly(img, [poly], fill, AA)
        cv2.polylines(img, [poly], True, edge, 1, AA)
    if ob.name:
        x, y = view.px(cx, cy)
        _text(img, ob.name, (x, y + 4), 0.38, COLOURS["text"], anchor="centre")


def _path(img: np.ndarray, view: WorldView, points: Sequence[Sequence[float] | None], colour, thickness: int) -> None:
    """A polyline broken wherever a point is missing."""
    run: list[Sequence[float]] = []
    for p in [*points, None]:
        if p is None:
            if len(run) > 1:
                cv2.polylines(img, [view.pts(run)], False, colour, thickness, AA)
            elif len(run) == 1:
                cv2.circle(img, view.px(*run[0][:2]), thickness, colour, -1, AA)
            run = []
        else:
            run.append(p)


def _start_end(img: np.ndarray, view: WorldView, points: Sequence[Sequence[float] | None], colour) -> None:
    have = [p for p in points if p is not None]
    if not have:
        return
    cv2.circle(img, view.px(*have[0][:2]), 7, colour, -1, AA)
    cv2.circle(img, view.px(*have[0][:2]), 7, COLOURS["background"], 1, AA)
    x, y = view.px(*have[-1][:2])
    cv2.rectangle(img, (x - 6, y - 6), (x + 6, y + 6), colour, -1)
    cv2.rectangle(img, (x - 6, y - 6), (x + 6, y + 6), COLOURS["background"], 1)


def _cross(img: np.ndarray, centre: tuple[int, int], colour, r: int = 7) -> None:
    x, y = centre
    cv2.line(img, (x - r, y - r), (x + r, y + r), colour, 3, AA)
    cv2.line(img, (x - r, y + r), (x + r, y - r), colour, 3, AA)


def world_panel(lines: Sequence[dict[str, Any]], scenario: Scenario, width: int, ev: Events) -> np.ndarray:
    view = WorldView(scenario.world.size_m, width)
    img = np.full((view.height, width, 3), COLOURS["background"], np.uint8)
    x0, y0 = view.px(0, view.sy)
    x1, y1 = view.px(view.sx, 0)
    cv2.rectangle(img, (x0, y0), (x1, y1), COLOURS["floor"], -1)
    step = nice_step(max(view.sx, view.sy), 10)
    for gx in np.arange(0.0, view.sx + 1e-9, step):
        cv2.line(img, view.px(gx, 0), view.px(gx, view.sy), COLOURS["grid"], 1)
        _text(img, _fmt(gx, step), (view.px(gx, 0)[0], y1 + 16), 0.4, COLOURS["axis"], anchor="centre")
    for gy in np.arange(0.0, view.sy + 1e-9, step):
        cv2.line(img, view.px(0, gy), view.px(view.sx, gy), COLOURS["grid"], 1)
        _text(img, _fmt(gy, step), (x0 - 8, view.px(0, gy)[1] + 5), 0.4, COLOURS["axis"], anchor="right")
    _text(img, "x (m)", (x1, y1 + 30), 0.4, COLOURS["axis"], anchor="right")
    _text(img, "y (m)", (x0 - 8, y0 - 10), 0.4, COLOURS["axis"], anchor="right")
    for ob in scenario.world.obstacles:
        _obstacle(img, view, ob)
    cv2.rectangle(img, (x0, y0), (x1, y1), COLOURS["wall"], 3)
    # scale bar: one metre, bottom left inside the room
    bx, by = view.px(0.25, 0.25)
    cv2.line(img, (bx, by), (bx + int(round(view.scale)), by), COLOURS["text"], 3)
    _text(img, "1 m", (bx + int(round(view.scale)) // 2, by - 7), 0.42, anchor="centre")

    others: dict[str, list] = {}
    for ln in lines:
        for name in set(others) | set(ln.get("others_gt") or {}):
            others.setdefault(name, []).append((ln.get("others_gt") or {}).get(name))
    for pts in others.values():
        _path(img, view, pts, COLOURS["others"], 1)
    truth = [ln.get("target_gt") for ln in lines]
    est = [ln.get("target_est") for ln in lines]
    robot = [ln.get("robot_pose_gt") or ln.get("robot_pose") for ln in lines]
    _path(img, view, truth, COLOURS["target"], 2)
    _path(img, view, est, COLOURS["estimate"], 1)
    _path(img, view, robot, COLOURS["robot"], 2)
    for pts, colour in ((truth, COLOURS["target"]), (est, COLOURS["estimate"]), (robot, COLOURS["robot"])):
        _start_end(img, view, pts, colour)
    last_pose = next((p for p in reversed(robot) if p is not None), None)
    if last_pose is not None and len(last_pose) >= 3:  # heading at the end
        x, y, th = last_pose[:3]
        cv2.arrowedLine(img, view.px(x, y), view.px(x + 0.45 * math.cos(th), y + 0.45 * math.sin(th)),
                        COLOURS["robot"], 2, AA, tipLength=0.35)

    def where(i: int) -> list[float] | None:
        if truth[i] is not None:
            return truth[i]
        return next((est[j] for j in range(i, -1, -1) if est[j] is not None), None)

    for i in ev.lost:
        p = where(i)
        if p is not None:
            _cross(img, view.px(*p[:2]), COLOURS["lost"])
    for i in ev.reacquired:
        p = where(i)
        if p is not None:
            cv2.circle(img, view.px(*p[:2]), 9, COLOURS["reacquired"], 3, AA)
    return img


def _legend(width: int, entries: Sequence[tuple[str, Any]]) -> np.ndarray:
    """Rows of swatches and labels; a swatch is a colour (a line), or (kind, colour) for a marker."""
    row_h, x, rows = 24, MARGIN_L, [[]]
    for label, swatch in entries:
        w = 34 + cv2.getTextSize(label, FONT, 0.42, 1)[0][0] + 22
        if x + w > width - MARGIN_R and rows[-1]:
            rows.append([])
            x = MARGIN_L
        rows[-1].append((x, label, swatch))
        x += w
    img = np.full((row_h * len(rows) + 6, width, 3), COLOURS["background"], np.uint8)
    for r, row in enumerate(rows):
        y = 16 + r * row_h
        for x, label, swatch in row:
            kind, colour = swatch if isinstance(swatch[0], str) else ("line", swatch)
            if kind == "line":
                cv2.line(img, (x, y - 4), (x + 26, y - 4), colour, 3, AA)
            elif kind == "band":
                cv2.rectangle(img, (x, y - 11), (x + 26, y + 3), colour, -1)
            elif kind == "cross":
                _cross(img, (x + 13, y - 4), colour, 6)
            elif kind == "ring":
                cv2.circle(img, (x + 13, y - 4), 7, colour, 3, AA)
            elif kind == "startend":
                cv2.circle(img, (x + 6, y - 4), 6, colour, -1, AA)
                cv2.rectangle(img, (x + 16, y - 10), (x + 27, y + 1), colour, -1)
            _text(img, label, (x + 34, y), 0.42)
    return img


class TimeAxis:
    def __init__(self, t0: float, t1: float, width: int) -> None:
        self.t0, self.t1 = t0, t1 if t1 > t0 else t0 + 1.0
        self.x0, self.x1 = MARGIN_L, width - MARGIN_R

    def x(self, t: float) -> int:
        return int(round(self.x0 + (t - self.t0) / (self.t1 - self.t0) * (self.x1 - self.x0)))

    def ticks(self) -> list[float]:
        step = nice_step(self.t1 - self.t0, 10)
        first = math.ceil(self.t0 / step) * step
        return [float(v) for v in np.arange(first, self.t1 + 1e-9, step)]


def error_panel(lines: Sequence[dict[str, Any]], axis: TimeAxis, width: int, ev: Events, height: int = 190
                ) -> np.ndarray:
    img = np.full((height, width, 3), COLOURS["background"], np.uint8)
    top, bottom = 28, height - 34
    _text(img, "estimate error against ground truth (m)", (axis.x0, 18), 0.48)
    t = [float(ln["t"]) for ln in lines]
    err = [error_m(ln) for ln in lines]
    have = [e for e in err if e is not None]
    ymax = max(have, default=0.0)
    step = nice_step(max(ymax, 0.05), 4)
    ytop = step * max(1, math.ceil(ymax / step - 1e-9))

    def y(v: float) -> int:
        return int(round(bottom - v / ytop * (bottom - top)))

    for v in np.arange(0.0, ytop + 1e-9, step):
        cv2.line(img, (axis.x0, y(v)), (axis.x1, y(v)), COLOURS["grid"], 1)
        _text(img, _fmt(float(v), step), (axis.x0 - 6, y(v) + 5), 0.4, COLOURS["axis"], anchor="right")
    for tv in axis.ticks():
        cv2.line(img, (axis.x(tv), bottom), (axis.x(tv), bottom + 4), COLOURS["axis"], 1)
        _text(img, _fmt(tv, nice_step(axis.t1 - axis.t0, 10)), (axis.x(tv), bottom + 18), 0.4, COLOURS["axis"],
              anchor="centre")
    _text(img, "time (s)", (axis.x1, height - 2), 0.4, COLOURS["axis"], anchor="right")
    for idx, colour in ((ev.lost, COLOURS["lost"]), (ev.reacquired, COLOURS["reacquired"])):
        for i in idx:
            cv2.line(img, (axis.x(t[i]), top), (axis.x(t[i]), bottom), colour, 1)
    if not have:
        _text(img, "no ground truth or no estimate in the trace", ((axis.x0 + axis.x1) // 2, (top + bottom) // 2),
              0.5, COLOURS["axis"], anchor="centre")
    run: list[tuple[int, int]] = []
    for ti, e in [*zip(t, err, strict=True), (None, None)]:
        if e is None:
            if len(run) > 1:
                cv2.polylines(img, [np.array(run, np.int32).reshape(-1, 1, 2)], False, COLOURS["error"], 2, AA)
            elif run:
                cv2.circle(img, run[0], 2, COLOURS["error"], -1, AA)
            run = []
        else:
            run.append((axis.x(ti), y(e)))
    cv2.rectangle(img, (axis.x0, top), (axis.x1, bottom), COLOURS["axis"], 1)
    return img


def mode_colour(mode: str) -> tuple[int, int, int]:
    if mode in MODE_COLOURS:
        return MODE_COLOURS[mode]
    h = sum(ord(c) * 31 ** i for i, c in enumerate(mode)) % 997  # a mode this file does not know: stable colour
    return (60 + h % 160, 60 + (h * 7) % 160, 60 + (h * 13) % 160)


def mode_panel(lines: Sequence[dict[str, Any]], axis: TimeAxis, width: int) -> np.ndarray:
    band_h = 22
    img = np.full((band_h + 30, width, 3), COLOURS["background"], np.uint8)
    _text(img, "mode", (axis.x0, 16), 0.48)
    top = 24
    t = [float(ln["t"]) for ln in lines]
    for i, ln in enumerate(lines):
        x0 = axis.x(t[i])
        x1 = axis.x(t[i + 1]) if i + 1 < len(t) else axis.x1
        cv2.rectangle(img, (x0, top), (max(x0, x1 - 1), top + band_h), mode_colour(str(ln.get("mode"))), -1)
    cv2.rectangle(img, (axis.x0, top), (axis.x1, top + band_h), COLOURS["axis"], 1)
    present = list(dict.fromkeys(str(ln.get("mode")) for ln in lines))
    order = [m for m in MODE_COLOURS if m in present] + [m for m in present if m not in MODE_COLOURS]
    legend = _legend(width, [(m.replace("_", " "), ("band", mode_colour(m))) for m in order])
    return np.vstack([img, legend])


def title_panel(text: str, width: int) -> np.ndarray:
    img = np.full((34, width, 3), COLOURS["background"], np.uint8)
    _text(img, text, (MARGIN_L, 23), 0.55, thickness=1)
    return img


def draw_run(lines: Sequence[dict[str, Any]], scenario: Scenario, width: int = 1000, title: str | None = None
             ) -> np.ndarray:
    """The whole picture (BGR uint8) for one robot's trace lines."""
    if not lines:
        raise ValueError("no trace lines to draw")
    if width < 400:
        raise ValueError(f"width {width} px is too small to draw (at least 400)")
    ev = events(lines)
    errs = [e for e in (error_m(ln) for ln in lines) if e is not None]
    if title is None:
        rmse = f"{math.sqrt(sum(e * e for e in errs) / len(errs)):.3f} m" if errs else "n/a"
        coverage = 100 * sum(ln.get("target_est") is not None for ln in lines) / len(lines)
        title = (f"{scenario.name}: {lines[0]['robot']}, {len(lines)} ticks ({lines[-1]['t'] - lines[0]['t']:.1f} s), "
                 f"RMSE {rmse}, estimate on {coverage:.0f}% of ticks, lost {len(ev.lost)}x, "
                 f"reacquired {len(ev.reacquired)}x")
    legend = [("target (true)", COLOURS["target"]), ("estimate", COLOURS["estimate"]), ("robot", COLOURS["robot"])]
    if any(ln.get("others_gt") for ln in lines):
        legend.append(("others (true)", COLOURS["others"]))
    legend += [("start / end", ("startend", COLOURS["axis"])), ("lost the target", ("cross", COLOURS["lost"])),
               ("reacquired", ("ring", COLOURS["reacquired"]))]
    t0, t1 = float(lines[0]["t"]), float(lines[-1]["t"])
    axis = TimeAxis(t0, t1 + ((t1 - t0) / (len(lines) - 1) if len(lines) > 1 else 1.0), width)  # to the last tick's end
    return np.vstack([title_panel(title, width), world_panel(lines, scenario, width, ev), _legend(width, legend),
                      error_panel(lines, axis, width, ev), mode_panel(lines, axis, width)])
