"""Mapping: log-odds properties, beams against an independent Bresenham, the queries the mission uses,
map_server files, the temperature layer and radiometry, extrinsics, scan matching, objects, metrics, rerun."""

from __future__ import annotations

import json
import math
import re

import cv2
import numpy as np
import pytest
import rerun as rr
from hypothesis import given, settings
from hypothesis import strategies as st
from rerun.chunk import RrdReader

from app.viz.map_layers import log_map_layers
from bench.bench_mapping import naive_scan_update
from perception.cameras import PinholeCamera, world_to_optical
from perception.frames import CameraInfo, LaserInfo
from perception.mapping import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    CameraLaserExtrinsics,
    GridConfig,
    ObjectsLayer,
    OccupancyGrid,
    Radiometry,
    ScanMatcher,
    TemperatureLayer,
    beam_ends,
    map_accuracy,
    surface_temperatures,
)
from perception.mapping.grid import logit
from perception.mapping.io import read_occupancy, read_temperature, write_occupancy, write_temperature
from sim_fixtures.builder import box, build_scenario, cylinder, human, tracker
from sim_fixtures.truth_map import rasterise_truth
from tests.grids import free_grid, occupy

CFG = GridConfig(resolution_m=0.05, size_m=(10.0, 8.0), origin_m=(-1.025, -1.025))


def _cell_grid() -> OccupancyGrid:
    return OccupancyGrid(GridConfig(resolution_m=0.1, size_m=(2.0, 1.0), origin_m=(0.0, 0.0), hit_free_margin_m=0.0))


def _scan_cell(grid: OccupancyGrid, hit: bool) -> None:
    """One beam from (0.05, 0.55) to cell (15, 5): a hit there, or a beam that passes through it."""
    end = (1.55, 0.55) if hit else (1.95, 0.55)
    grid.update_scan((0.05, 0.55), np.array([end]), np.array([hit]))


# -- log-odds --------------------------------------------------------------------------------------------------
@settings(max_examples=60, deadline=None)
@given(st.lists(st.booleans(), min_size=1, max_size=40))
def test_log_odds_is_the_clamped_sum_of_the_updates(events: list[bool]) -> None:
    g = _cell_grid()
    want = 0.0
    for hit in events:
        _scan_cell(g, hit)
        want = min(max(want + (logit(0.7) if hit else logit(0.4)), logit(0.12)), logit(0.97))
    assert g.log_odds[5, 15] == pytest.approx(want, abs=1e-5)
    p = g.probabilities()[5, 15]
    assert 0.12 - 1e-6 <= p <= 0.97 + 1e-6
    cls = g.classes()[5, 15]
    assert cls == (OCCUPIED if want > logit(0.65) else FREE if want < logit(0.196) else UNKNOWN)


@settings(max_examples=30, deadline=None)
@given(st.integers(min_value=8, max_value=40))
def test_repeated_hits_saturate_and_a_saturated_cell_can_still_change(n: int) -> None:
    g = _cell_grid()
    for _ in range(n):
        _scan_cell(g, True)
    assert g.log_odds[5, 15] == pytest.approx(logit(0.97))
    assert g.probabilities()[5, 15] == pytest.approx(0.97, abs=1e-5)
    frees = 0
    while g.classes()[5, 15] != FREE:  # clamping keeps the way back short, however many hits there were
        _scan_cell(g, False)
        frees += 1
    assert frees == math.floor((logit(0.97) - logit(0.196)) / -logit(0.4)) + 1


def test_free_then_hit_and_hit_then_free_in_one_scan_order() -> None:
    g = _cell_grid()
    for _ in range(5):
        _scan_cell(g, False)
    assert g.classes()[5, 15] == FREE
    hits = 0
    while g.classes()[5, 15] != OCCUPIED:  # returns undo the passes, but not at once
        _scan_cell(g, True)
        hits += 1
    assert hits == math.floor((logit(0.65) - logit(0.12)) / logit(0.7)) + 1 == 4
    # in a scan where one beam passes through a cell and another ends in it, the hit wins
    g2 = _cell_grid()
    g2.update_scan((0.05, 0.55), np.array([[1.55, 0.55], [1.95, 0.55]]), np.array([True, True]))
    assert g2.log_odds[5, 15] == pytest.approx(logit(0.7))


def test_beam_cells_follow_the_segment_and_max_range_beams_mark_nothing() -> None:
    g = OccupancyGrid(CFG)
    origin = np.array([1.0, 1.0])
    ends, hit = beam_ends(origin, np.array([0.3, 1.2]), np.array([4.0, np.nan]), 30.0, 3.0)
    assert hit.tolist() == [True, False]
    assert np.hypot(*(ends[1] - origin)) == pytest.approx(3.0)
    g.update_scan(origin, ends, hit)
    touched = np.argwhere(g.log_odds != 0)  # (row, col)
    centres = g.cell_centre(touched[:, ::-1])
    def off_line(e: np.ndarray) -> np.ndarray:  # perpendicular distance of the cell centres to the beam
        u = (e - origin) / np.linalg.norm(e - origin)
        rel = centres - origin
        return np.abs(rel[:, 0] * u[1] - rel[:, 1] * u[0])

    d = np.minimum(off_line(ends[0]), off_line(ends[1]))
    assert d.max() <= 0.05  # Bresenham between the end cells: every touched cell within a cell of a beam
    assert g.state(ends[0]) == OCCUPIED  # one return is enough (p_hit 0.7 > occupied_thresh 0.65)
    assert (g.log_odds > 0).sum() == 1  # the one return; the max-range beam marks no cell occupied
    assert g.state(origin + 0.5 * (ends[1] - origin)) == UNKNOWN  # one pass is not yet "free"
    beyond = origin + 1.1 * (ends[1] - origin)
    assert g.log_odds[tuple(g.to_cell(beyond)[::-1])] == 0


def test_scan_update_agrees_with_an_independent_bresenham() -> None:
    rng = np.random.default_rng(1)
    for _ in range(10):
        a, b = OccupancyGrid(CFG), OccupancyGrid(CFG)
        origin = rng.uniform([1.0, 1.0], [7.0, 5.0])
        angles = np.linspace(-2.3, 2.3, 400) + rng.uniform(-3, 3)
        ranges = rng.uniform(0.3, 5.0, 400)
        ranges[rng.random(400) < 0.1] = np.nan
        ends, hit = beam_ends(origin, angles, ranges, 30.0, 4.0)
        a.update_scan(origin, ends, hit)
        naive_scan_update(b, origin, ends, hit)
        assert np.array_equal(a.log_odds > 0, b.log_odds > 0)  # the same returns
        fa, fb = a.log_odds < 0, b.log_odds < 0
        # the same free cells but where two Bresenham variants step differently (about 3 % of a line's cells)
        assert np.count_nonzero(fa & fb) / np.count_nonzero(fa | fb) > 0.85
        assert abs(int(fa.sum()) - int(fb.sum())) < 0.02 * fa.sum()


def test_grid_config_refuses_bad_values() -> None:
    with pytest.raises(ValueError, match="resolution_m must be > 0"):
        GridConfig(resolution_m=0.0)
    with pytest.raises(ValueError, match="p_min < p_miss < 0.5 < p_hit"):
        GridConfig(p_hit=0.4)
    with pytest.raises(ValueError, match="too many"):
        GridConfig(resolution_m=0.001, size_m=(100.0, 100.0))


# -- queries for the mission --------------------------------------------------------------------------------
def _room_map() -> OccupancyGrid:
    """A map of a 6 x 4 m room with a 1 m box at (3, 2), built from noise-free scans from three poses."""
    g = OccupancyGrid(CFG)
    box_c, half = np.array([3.0, 2.0]), 0.5
    for origin in ([1.0, 1.0], [5.0, 3.0], [1.0, 3.2]):
        o = np.array(origin)
        ang = np.linspace(-math.pi, math.pi, 1440, endpoint=False)
        d = np.stack([np.cos(ang), np.sin(ang)], axis=1)
        with np.errstate(divide="ignore", invalid="ignore"):
            tw = np.min(np.stack([np.where(d[:, 0] > 0, (6 - o[0]) / d[:, 0], np.where(d[:, 0] < 0, -o[0] / d[:, 0],
                                                                                      np.inf)),
                                  np.where(d[:, 1] > 0, (4 - o[1]) / d[:, 1], np.where(d[:, 1] < 0, -o[1] / d[:, 1],
                                                                                      np.inf))]), axis=0)
            t1, t2 = (box_c - half - o) / d, (box_c + half - o) / d
            tn = np.max(np.minimum(t1, t2), axis=1)
            tf = np.min(np.maximum(t1, t2), axis=1)
        tb = np.where((tf >= tn) & (tn > 0), tn, np.inf)
        r = np.minimum(tw, tb)
        for _ in range(4):
            ends, hit = beam_ends(o, ang, r, 30.0, 10.0)
            g.update_scan(o, ends, hit)
    return g


@pytest.fixture(scope="module")
def room() -> OccupancyGrid:
    return _room_map()


def test_queries_the_search_behaviour_uses(room: OccupancyGrid) -> None:
    assert room.is_free((1.5, 1.5))
    assert not room.is_free((3.0, 2.0))  # inside the box: never seen, unknown, so not free
    assert room.is_occupied((2.5, 2.0)) or room.is_occupied((2.5 - 0.05, 2.0))
    assert not room.is_free((2.4, 2.0), clearance_m=0.2)  # free, but too close to the box
    assert room.is_free((1.5, 1.5), clearance_m=0.4)
    assert room.occupied_along((1.0, 2.0), (5.0, 2.0))  # through the box
    assert not room.occupied_along((1.0, 1.0), (5.0, 1.0))
    hit = room.first_occupied_along((1.0, 2.0), (5.0, 2.0))
    assert hit[0] == pytest.approx(2.5, abs=0.06)
    inside = room.nearest_free((3.0, 2.0), max_radius_m=1.5, clearance_m=0.2)
    assert inside is not None and np.hypot(*(inside - (3.0, 2.0))) > 0.69
    assert room.is_free(inside, clearance_m=0.2)
    assert room.nearest_free((3.0, 2.0), max_radius_m=0.3) is None
    assert room.state(np.array([[1.5, 1.5], [30.0, 30.0]])).tolist() == [FREE, UNKNOWN]


def test_metrics_against_the_rasterised_truth(room: OccupancyGrid) -> None:
    sc = build_scenario(target=human([(5.5, 0.5)]), robots=[tracker((1.0, 1.0, 0.0))],
                        obstacles=[box((3.0, 2.0), (1.0, 1.0, 1.0)), box((5.0, 3.5), (0.2, 0.2, 0.1))],
                        size_m=(6.0, 4.0))
    truth = rasterise_truth(sc, CFG, scan_height_m=0.2)
    assert not np.any(truth.surface & truth.free)
    # a perfect map scores 1
    perfect = map_accuracy(truth.classes(), truth.surface, truth.free)
    assert perfect.cell_accuracy == perfect.coverage == perfect.occupied_iou == 1.0
    # the 10 cm box is under the scan plane: not in the truth
    assert truth.free[tuple(OccupancyGrid(CFG).to_cell((5.0, 3.5))[::-1])]
    acc = map_accuracy(room.classes(), truth.surface, truth.free, truth.dont_care)
    assert acc.cell_accuracy > 0.99 and acc.coverage > 0.95
    assert acc.occupied_iou > 0.85 and acc.occupied_precision_1cell > 0.99
    # a person's don't-care disc leaves the cells near it out
    t2 = rasterise_truth(sc, CFG, actor_positions={"p": (1.5, 1.5)})
    assert map_accuracy(room.classes(), t2.surface, t2.free, t2.dont_care).cells_evaluated < acc.cells_evaluated
    with pytest.raises(ValueError, match="shapes differ"):
        map_accuracy(room.classes()[1:], truth.surface, truth.free)


# -- files ------------------------------------------------------------------------------------------------------
def _yaml(path) -> dict:
    """An independent reader for the flat map_server YAML."""
    out = {}
    for line in path.read_text().splitlines():
        m = re.match(r"^(\w+):\s*(.+)$", line)
        if m:
            v = m.group(2)
            out[m.group(1)] = json.loads(v) if v[0] in "[-0123456789" else v
    return out


def test_map_server_pair_is_readable_and_consistent(room: OccupancyGrid, tmp_path) -> None:
    pgm, yml = write_occupancy(room, tmp_path)
    meta = _yaml(yml)
    assert meta["image"] == "map.pgm" and meta["mode"] == "trinary" and meta["negate"] == 0
    assert meta["resolution"] == 0.05 and meta["origin"] == [-1.025, -1.025, 0.0]
    assert (meta["occupied_thresh"], meta["free_thresh"]) == (0.65, 0.196)
    assert pgm.read_bytes()[:2] == b"P5"
    img = cv2.imread(str(pgm), cv2.IMREAD_UNCHANGED)
    assert img.dtype == np.uint8 and img.shape == room.shape
    assert set(np.unique(img).tolist()) == {0, 205, 254}
    # map_server's reading: p = (255 - v) / 255 against the thresholds, row 0 at the top (largest y)
    p = (255.0 - img) / 255.0
    cls = np.where(p > meta["occupied_thresh"], OCCUPIED, np.where(p < meta["free_thresh"], FREE, UNKNOWN))
    assert np.array_equal(cls[::-1], room.classes())
    row, col = img.shape[0] - 1 - int((1.5 - meta["origin"][1]) / 0.05), int((1.5 - meta["origin"][0]) / 0.05)
    assert img[row, col] == 254  # world (1.5, 1.5) is free
    back, _ = read_occupancy(yml)
    assert np.array_equal(back, room.classes())


def test_temperature_layer_keeps_highest_and_latest_and_round_trips(tmp_path) -> None:
    layer = TemperatureLayer(CFG)
    pts = np.array([[1.0, 1.0], [2.0, 1.0], [2.0, 1.0]])
    layer.update(pts, np.array([30.0, 50.0, np.nan]), t=1.0)
    layer.update(pts[:2], np.array([25.0, 60.0]), t=2.0)
    assert layer.at((1.0, 1.0)) == (30.0, 25.0)
    assert layer.at((2.0, 1.0)) == (60.0, 60.0)
    assert math.isnan(layer.at((5.0, 5.0))[0])
    hi, latest, yml = write_temperature(layer, tmp_path)
    meta = _yaml(yml)
    img = cv2.imread(str(hi), cv2.IMREAD_UNCHANGED)
    assert img.dtype == np.uint16 and meta["unknown_value"] == 0
    r, c = img.shape[0] - 1 - int((1.0 - meta["origin"][1]) / 0.05), int((2.0 - meta["origin"][0]) / 0.05)
    assert meta["offset_c"] + img[r, c] * meta["scale_c"] == pytest.approx(60.0, abs=0.006)
    back, _ = read_temperature(yml, latest=True)
    assert np.allclose(back, layer.latest, equal_nan=True, atol=0.006)
    spots = layer.hot_spots(45.0, min_cells=1)
    assert len(spots) == 1 and spots[0].max_c == 60.0


# -- radiometry, extrinsics, projection ------------------------------------------------------------------------
def test_radiometry_inverts_the_simulator_mapping() -> None:
    from sim_fixtures.sensors import thermal_grey_levels

    r = Radiometry(0.0, 100.0)
    temps = np.array([5.0, 21.0, 37.5, 60.0, 99.0])
    assert np.allclose(r.to_celsius(np.rint(thermal_grey_levels(temps, (0.0, 100.0)))), temps, atol=r.c_per_level / 2)
    img = np.rint(r.to_grey(np.array([[20.0, 30.0, 50.0]]))).astype(np.uint8)
    narrow = Radiometry(14.0, 44.0)
    assert np.allclose(narrow.to_celsius(r.remap(img, narrow)), [[20.0, 30.0, 44.0]], atol=0.4)  # clips at 44
    with pytest.raises(ValueError, match="no radiometric calibration"):
        Radiometry.from_info(CameraInfo("c", "pinhole", 10, 10, 5, 5, 5, 5))


LASER = LaserInfo("laser", 3, -0.1, 0.1, 0.1, 30.0, mount_m=(0.12, 0.0, 0.20), yaw_rad=0.05)
CAM = PinholeCamera.from_hfov(320, 240, 25.0).info("thermal", (0.10, 0.02, 0.60), -0.03, "thermal")


def test_extrinsics_from_mounts_agree_with_the_camera_model() -> None:
    ex = CameraLaserExtrinsics.from_mounts(CAM, LASER)
    pose = (2.0, 1.0, 0.4)
    p_l = np.array([[3.0, 0.5, 0.1], [5.0, -1.0, 0.4]])
    # the same points through the body and world frames (perception.cameras)
    c, s = math.cos(LASER.yaw_rad), math.sin(LASER.yaw_rad)
    body = np.stack([0.12 + c * p_l[:, 0] - s * p_l[:, 1], s * p_l[:, 0] + c * p_l[:, 1], 0.2 + p_l[:, 2]], axis=1)
    cw, sw = math.cos(0.4), math.sin(0.4)
    world = np.stack([2.0 + cw * body[:, 0] - sw * body[:, 1], 1.0 + sw * body[:, 0] + cw * body[:, 1], body[:, 2]],
                     axis=1)
    assert np.allclose(p_l @ ex.rotation.T + ex.translation, world_to_optical(world, pose, CAM), atol=1e-12)
    phi, delta = ex.rotation.T, -ex.rotation.T @ ex.translation  # P_L = phi P_C + delta
    back = CameraLaserExtrinsics.from_camera_to_laser(phi, delta)
    assert np.allclose(back.rotation, ex.rotation) and np.allclose(back.translation, ex.translation)
    assert np.allclose(CameraLaserExtrinsics.from_dict(ex.as_dict()).rotation, ex.rotation)


def test_surface_temperatures_read_the_strip_above_each_return() -> None:
    ex = CameraLaserExtrinsics.from_mounts(CAM, LASER)
    cam = PinholeCamera(CAM.width, CAM.height, CAM.fx, CAM.fy, CAM.cx, CAM.cy)
    r = Radiometry(0.0, 100.0)
    img = np.full((240, 320), int(r.to_grey(20.0)), np.uint8)
    pts = np.array([[4.0, 0.0], [4.0, 0.3], [4.0, 3.0], [-2.0, 0.0]])  # ahead, ahead-left, far outside, behind
    uv = cam.project(pts_c := (np.c_[pts[:2], [0.3, 0.3]] @ ex.rotation.T + ex.translation))[0]
    assert np.all(pts_c[:, 2] > 0)
    col = int(round(uv[1, 0]))
    img[:, col - 1:col + 2] = int(round(r.to_grey(60.0)))  # a hot vertical line where the second return stands
    t = surface_temperatures(pts, img, cam, ex, r, laser_height_m=0.2)
    assert t[0] == pytest.approx(20.0, abs=0.4) and t[1] == pytest.approx(60.0, abs=0.4)
    assert np.isnan(t[2]) and np.isnan(t[3])


# -- scan matching ---------------------------------------------------------------------------------------------
def test_scan_matching_pulls_a_drifted_pose_back(room: OccupancyGrid) -> None:
    truth = np.array([2.0, 3.0, 0.1])
    ang = np.linspace(-2.35, 2.35, 1081)
    o = truth[:2]
    d = np.stack([np.cos(truth[2] + ang), np.sin(truth[2] + ang)], axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.minimum(np.where(d[:, 0] > 0, (6 - o[0]) / d[:, 0], -o[0] / d[:, 0]),
                       np.where(d[:, 1] > 0, (4 - o[1]) / d[:, 1], -o[1] / d[:, 1]))
        t1, t2 = (np.array([2.5, 1.5]) - o) / d, (np.array([3.5, 2.5]) - o) / d
        tn, tf = np.max(np.minimum(t1, t2), axis=1), np.min(np.maximum(t1, t2), axis=1)
    r = np.minimum(r, np.where((tf >= tn) & (tn > 0), tn, np.inf))
    pts = np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1)
    prior = truth + np.array([0.07, -0.05, 0.025])
    res = ScanMatcher().match(room, pts, (0.0, 0.0, 0.0), prior, np.diag([0.05 ** 2, 0.05 ** 2, 0.02 ** 2]))
    assert res.accepted and res.inlier_share > 0.9
    assert np.hypot(*(res.pose[:2] - truth[:2])) < 0.025  # from 8.6 cm off to within half a cell
    assert abs(res.pose[2] - truth[2]) < math.radians(0.3)
    empty = ScanMatcher().match(OccupancyGrid(CFG), pts, (0.0, 0.0, 0.0), prior, np.eye(3) * 0.01)
    assert not empty.accepted and np.array_equal(empty.pose, prior)


# -- objects ---------------------------------------------------------------------------------------------------
def test_objects_merge_by_class_and_distance() -> None:
    layer = ObjectsLayer()
    a = layer.observe("person", (1.0, 1.0), 0.8, t=1.0)
    b = layer.observe("person", (1.4, 1.0), 0.4, t=2.0, temperature_c=31.0)
    assert a is b and len(layer) == 1
    assert (a.count, a.first_seen, a.last_seen, a.last_xy) == (2, 1.0, 2.0, (1.4, 1.0))
    assert a.x == pytest.approx((1.0 * 0.8 + 1.4 * 0.4) / 1.2) and a.confidence == 0.8 and a.temperature_c == 31.0
    layer.observe("robot", (1.2, 1.0), 0.9, t=3.0)  # another class: another object
    far = layer.observe("person", (2.13, 1.0), 0.5, t=4.0)  # 1 m away: beyond the 0.8 m gate
    assert len(layer) == 3 and far.id != a.id
    # a strong detection between them pulls the second within the gate of the first: they become one
    layer.observe("person", (1.7, 1.0), 0.9, t=5.0)
    people = layer.of_label("person")
    assert len(people) == 1 and people[0].count == 4 and people[0].id == a.id
    assert (people[0].first_seen, people[0].last_seen) == (1.0, 5.0)
    # hot spots have a wider gate (the centroid moves with the face seen)
    h = layer.observe("hot_spot", (5.0, 5.0), 1.0, t=1.0, temperature_c=70.0)
    assert layer.observe("hot_spot", (6.2, 5.0), 1.0, t=2.0, temperature_c=75.0) is h and h.temperature_c == 75.0
    with pytest.raises(ValueError, match="non-finite"):
        layer.observe("person", (math.nan, 1.0), 0.5, t=1.0)


def test_last_known_target_is_one_replaced_object() -> None:
    layer = ObjectsLayer()
    layer.observe("person", (1.0, 1.0), 0.9, t=1.0)
    k = layer.set_last_known_target((1.1, 1.0), t=2.0)
    k2 = layer.set_last_known_target((4.0, 2.0), t=3.0)
    assert k is k2 and (k.x, k.y, k.last_seen) == (4.0, 2.0, 3.0) and len(layer) == 2
    assert layer.keyed("target_last_known") is k
    assert [o.label for o in layer.near((1.0, 1.0), 0.5)] == ["person"]  # never merged with the detection
    data = json.loads(layer.dumps(min_count=2))
    assert [o["label"] for o in data["objects"]] == ["target_last_known"]  # keyed objects always kept


# -- rerun -----------------------------------------------------------------------------------------------------
def test_map_layers_logged_to_rerun(room: OccupancyGrid, tmp_path) -> None:
    temps = TemperatureLayer(CFG)
    temps.update(np.array([[2.5, 2.0]]), np.array([70.0]), 1.0)
    objects = ObjectsLayer()
    objects.observe("person", (1.5, 1.5), 0.91, 1.0)
    objects.observe("hot_spot", (2.5, 2.0), 1.0, 1.0, temperature_c=70.0)
    path = tmp_path / "map.rrd"
    rec = rr.RecordingStream("test_map_layers")
    rec.save(path)
    rec.set_time("tick", sequence=7)
    log_map_layers(rec, room, temps, objects)
    rec.flush()
    rec.disconnect()
    chunks = RrdReader(path).store().stream().to_chunks()
    entities = {c.entity_path for c in chunks}
    assert {"/world/map/occupancy", "/world/map/temperature", "/world/map/objects", "/world/map/objects_world",
            "/world/map/info"} <= entities
    labels = []
    for c in chunks:
        rb = c.to_record_batch()
        if c.entity_path == "/world/map/objects" and "Points2D:labels" in rb.schema.names:
            labels = rb.column("Points2D:labels").to_pylist()[-1]
            assert rb.column("tick").to_pylist() == [7]
    assert labels == ["person 0.91", "hot spot 70 C"]


def test_rasterised_truth_of_a_cylinder_is_a_ring() -> None:
    sc = build_scenario(target=human([(5.5, 0.5)]), robots=[tracker((1.0, 1.0, 0.0))],
                        obstacles=[cylinder((3.0, 2.0), 0.5, 1.0)], size_m=(6.0, 4.0))
    t = rasterise_truth(sc, CFG)
    g = OccupancyGrid(CFG)
    cells = g.cell_centre(np.argwhere(t.surface)[:, ::-1])
    near = np.abs(np.hypot(cells[:, 0] - 3.0, cells[:, 1] - 2.0) - 0.5) < 0.05
    walls = (np.abs(cells[:, 0]) < 0.04) | (np.abs(cells[:, 0] - 6) < 0.04) | (np.abs(cells[:, 1]) < 0.04) \
        | (np.abs(cells[:, 1] - 4) < 0.04)
    assert np.all(near | walls) and near.sum() > 40
    assert t.solid[tuple(g.to_cell((3.0, 2.0))[::-1])] and not t.free[tuple(g.to_cell((3.0, 2.0))[::-1])]


def test_mapper_takes_the_callers_pose_when_it_localises_itself() -> None:
    from perception.mapping import Mapper
    from sim_fixtures.simulator import Simulator

    sc = build_scenario(target=human([(5.5, 0.5)]), robots=[tracker((1.0, 1.0, 0.2), sensors=("laser",))],
                        obstacles=[box((3.0, 2.0), (1.0, 1.0, 1.0))], size_m=(6.0, 4.0), duration_s=1.0, dt_s=0.1)
    sim = Simulator(sc, render=False)
    m = Mapper((1.0, 1.0, 0.2), sim.laser_infos()["tracker"]["laser"], config=None)
    b = sim.reset()["tracker"]
    pose = m.update(b, pose=b.truth.robot_pose, cov=np.eye(3) * 1e-4)
    assert np.allclose(pose, b.truth.robot_pose) and m.path[-1][1:] == tuple(b.truth.robot_pose)
    assert m.localiser.stats.predictions == 0  # its own filter was not used
    assert (m.grid.classes() == OCCUPIED).sum() > 100


def test_occupied_within_lists_the_occupied_cells_in_the_disc() -> None:
    grid = occupy(free_grid(), 1.0, -0.2, 1.2, 0.2)  # a box 1-1.2 m ahead of the origin
    near = grid.occupied_within((0.0, 0.0), 1.15)
    assert len(near) > 0 and np.all(np.hypot(near[:, 0], near[:, 1]) <= 1.15)
    assert np.all((near[:, 0] >= 1.0) & (near[:, 0] <= 1.2))
    everything = grid.occupied_within((0.0, 0.0), 3.0)
    assert len(everything) == int(np.count_nonzero(grid.log_odds > grid.l_occ_thresh))
    assert grid.occupied_within((-3.0, 0.0), 1.0).shape == (0, 2)
    assert grid.occupied_within((50.0, 50.0), 1.0).shape == (0, 2)  # off the map
