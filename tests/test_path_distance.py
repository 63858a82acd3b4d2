"""perception.obstacles.path_distance: the distance along the arc a constant (v, wz) command drives to the first
obstacle points within a band either side of it, checked against a brute-force reference (the arc sampled every
millimetre, each point's nearest sample) and against its invariants."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.obstacles import corridor_distance, path_distance

HALF = 0.29


def reference(points: np.ndarray, curvature: float) -> list[tuple[float, float, bool]]:
    """Per point: (distance along, offset, ahead) from its nearest sample of the whole line or circle, sampled
    every millimetre; ahead when that sample lies on the first half-turn (the line's forward half)."""
    if abs(curvature) < 1e-6:
        s = np.arange(-6.0, 6.0, 0.001)
        xy, ahead = np.stack([s, np.zeros_like(s)], axis=1), s >= 0
    else:
        r = 1.0 / curvature
        s = np.arange(0.0, 2 * math.pi * abs(r), 0.001)
        xy = np.stack([abs(r) * np.sin(s / abs(r)), r * (1 - np.cos(s / abs(r)))], axis=1)  # centre (0, r)
        ahead = s <= math.pi * abs(r)
    out = []
    for p in points:
        d = np.hypot(xy[:, 0] - p[0], xy[:, 1] - p[1])
        i = int(np.argmin(d))
        out.append((float(s[i]), float(d[i]), bool(ahead[i])))
    return out


coords = st.floats(-1.5, 3.0, allow_nan=False)


@settings(max_examples=80, deadline=None)
@given(st.lists(st.tuples(coords, coords), min_size=1, max_size=12), st.floats(-2.0, 2.0))
def test_matches_the_sampled_arc(points, curvature) -> None:
    pts = np.array(points, dtype=float)
    ref = reference(pts, curvature)
    s_max = math.pi / abs(curvature) if abs(curvature) >= 1e-6 else math.inf
    # leave out points the sampling cannot place on one side of a boundary: the band's edges, the turn's ends
    keep = [abs(off - HALF) > 0.005 and abs(s) > 0.005 and abs(s - s_max) > 0.005 for s, off, _ in ref]
    pts, ref = pts[keep], [r for r, k in zip(ref, keep, strict=True) if k]
    want = min((s for s, off, ahead in ref if ahead and off <= HALF), default=math.inf)
    got = path_distance(pts, curvature, HALF, min_points=1)
    assert (math.isinf(got) and math.isinf(want)) or abs(got - want) < 0.002


@given(st.lists(st.tuples(st.floats(0.0, 3.0), st.floats(-1.0, 1.0)), min_size=2, max_size=20))
def test_straight_ahead_it_is_the_corridor_distance(points) -> None:
    pts = np.array(points, dtype=float)
    pts = pts[pts[:, 0] > 0]
    assert path_distance(pts, 0.0, HALF) == corridor_distance(pts, 2 * HALF)


@given(st.lists(st.tuples(coords, coords), min_size=1, max_size=12), st.floats(0.01, 2.0))
def test_a_right_turn_is_the_mirror_of_a_left_turn(points, curvature) -> None:
    pts = np.array(points, dtype=float)
    mirrored = pts * np.array([1.0, -1.0])
    assert path_distance(pts, curvature, HALF) == path_distance(mirrored, -curvature, HALF)


def test_a_point_on_the_arc_is_as_far_as_the_arc_length_to_it() -> None:
    r = 1.25
    for s in (0.3, 1.0, 2.5):
        p = np.array([[r * math.sin(s / r), r * (1 - math.cos(s / r))]] * 2)
        assert path_distance(p, 1 / r, HALF) == np.float64(s) or abs(path_distance(p, 1 / r, HALF) - s) < 1e-9


def test_what_lies_beside_the_band_or_behind_does_not_count() -> None:
    beside = np.array([[0.5, 0.3], [0.6, -0.31], [1.0, 0.35]])
    behind = np.array([[-0.3, 0.0], [-0.1, 0.05]])
    assert path_distance(beside, 0.0, HALF) == math.inf
    assert path_distance(behind, 0.0, HALF) == math.inf
    assert path_distance(behind, 1.0, HALF) == math.inf  # a left turn does not sweep back over its start
    # turning left, the arc bends toward what lies ahead on the left and away from what lies ahead on the right
    ahead_left = np.array([[0.8, 0.45], [0.8, 0.46]])
    assert path_distance(ahead_left, 0.0, HALF) == math.inf and path_distance(ahead_left, 1.0, HALF) < 1.0
    assert path_distance(ahead_left * [1, -1], 1.0, HALF) == math.inf
