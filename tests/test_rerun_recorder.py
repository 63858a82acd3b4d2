"""The rerun recording, read back with ``rerun.chunk.RrdReader``: every part of the picture is there, the
tree's node statuses in the recording are the trace's and the SnapshotVisitor's, the blueprint is sent,
images are JPEG and decimated as set, and recording changes nothing the robot does.

The main run is scripted (detector and tracker answer from ground truth, and fail from tick 12), so the
tree goes through success, failure and running branches in 45 ticks.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import py_trees
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rerun.chunk import RrdReader

from app import rerun_blueprint as bp
from app.cli import _parser, main
from app.config import mission_config
from app.mission import run_mission
from app.record_options import RecorderError, observers
from app.rerun_recorder import RecorderOptions, RerunRecorder, ellipse_axes, free_space_outline, rgba, viewer_url
from app.rerun_tree import STATUS_COLOURS, text_tree, tree_layout
from app.tree_log import apply_changes, status_map
from perception.obstacles import FreeSpace
from sim_fixtures.builder import build_scenario, robot_target, tracker
from sim_fixtures.scenario import load_scenario
from sim_fixtures.scripted import ScriptedDetector, ScriptedTracker

LOSE_AT = 12
TICKS = 45
SETTINGS = {"recovery": {"go_to_last_known_s": 1.0, "search_s": 1.0}}
STATUS_OF_COLOUR = {rgba(c): s for s, c in STATUS_COLOURS.items()}


def _scenario():
    return build_scenario(target=robot_target([(4.0, 3.0), (4.0, 3.0)], loop=False), robots=[tracker((1.5, 3.0, 0.0))],
                          obstacles=[{"kind": "box", "center_m": [6.5, 1.0], "size_m": [0.5, 0.5, 1.0]},
                                     {"kind": "cylinder", "center_m": [2.0, 5.2], "size_m": [0.2, 0.8]}],
                          duration_s=TICKS / 15, dt_s=1 / 15, size_m=(8.0, 6.0))


def _path_of(node: py_trees.behaviour.Behaviour) -> str:
    names = []
    while node is not None:
        names.append(node.name)
        node = node.parent
    return "/".join(reversed(names))


class _Capture:
    """A second observer: per tick, every node's status by path straight from the SnapshotVisitor, and whether
    the recorder's text tree equals py-trees' own ``unicode_tree`` for that tick."""

    def __init__(self) -> None:
        self.statuses: dict[int, dict[str, str]] = {}
        self.text_mismatches = 0
        self.layout = None

    def start(self, scenario: Any, runs: dict, cameras: dict) -> None:
        self.layout = tree_layout(runs["tracker"].tree.root)

    def tick(self, lines: dict, bundles: dict, runs: dict) -> None:
        run = runs["tracker"]
        visited = run.snapshot.visited
        self.statuses[lines["tracker"]["tick"]] = {
            _path_of(n): visited.get(n.id, py_trees.common.Status.INVALID).value for n in run.tree.root.iterate()}
        ours = text_tree(self.layout, status_map(run.tree.root, visited))
        theirs = py_trees.display.unicode_tree(run.tree.root, visited=visited,
                                               previously_visited=run.snapshot.previously_visited)
        self.text_mismatches += ours != theirs.rstrip("\n")

    def close(self, report: dict) -> None:
        pass


def _scripted_run(tmp: Path, recorder: RerunRecorder | None, capture: _Capture | None = None,
                  ticks: int = TICKS) -> list[dict[str, Any]]:
    det = ScriptedDetector(label="robot", drop=lambda tick: tick >= LOSE_AT)
    trk = ScriptedTracker(det, fail=lambda tick: tick >= LOSE_AT)
    trace = tmp / f"trace_{id(recorder)}.jsonl"
    obs = [o for o in (recorder, capture) if o is not None]
    run_mission(_scenario(), mission_config(SETTINGS), max_ticks=ticks, trace=trace, detector_factory=lambda r: det,
                tracker_factory=lambda r: (lambda: trk), before_tick=lambda r, b: det.see(b), observers=obs)
    return [json.loads(line) for line in trace.read_text().splitlines()]


class _Recording:
    """Rows of one recording by entity: (tick, value) pairs of a component, static values."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.reader = RrdReader(path)
        self.chunks = self.reader.store().stream().to_chunks()
        self.entities = {c.entity_path for c in self.chunks}

    def rows(self, entity: str, component: str) -> list[tuple[int, Any]]:
        out = []
        for c in self.chunks:
            if c.entity_path != entity or c.is_static:
                continue
            rb = c.to_record_batch()
            if component in rb.schema.names:
                out.extend(zip(rb.column("tick").to_pylist(), rb.column(component).to_pylist(), strict=True))
        return sorted(out, key=lambda r: r[0])

    def static(self, entity: str, component: str) -> Any:
        for c in self.chunks:
            if c.entity_path == entity and c.is_static:
                rb = c.to_record_batch()
                if component in rb.schema.names:
                    return rb.column(component).to_pylist()[-1]
        return None

    def views(self) -> dict[str, tuple[str, str]]:
        """Blueprint views: display name -> (view class, origin)."""
        bp_store = self.reader.store(store=self.reader.blueprints()[0])
        out = {}
        for c in bp_store.stream().to_chunks():
            rb = c.to_record_batch()
            if "ViewBlueprint:class_identifier" in rb.schema.names:
                name, kind, origin = (rb.column(f"ViewBlueprint:{k}").to_pylist()[-1][0]
                                      for k in ("display_name", "class_identifier", "space_origin"))
                out[name] = (kind, origin)
        return out


@pytest.fixture(scope="module")
def scripted(tmp_path_factory) -> tuple[_Recording, list[dict[str, Any]], _Capture]:
    tmp = tmp_path_factory.mktemp("rec")
    capture = _Capture()
    recorder = RerunRecorder(RecorderOptions(path=tmp / "run.rrd"))
    lines = _scripted_run(tmp, recorder, capture)
    assert py_trees.blackboard.Blackboard.activity_stream is None  # the recorder put things back as it found them
    return _Recording(tmp / "run.rrd"), lines, capture


def test_the_recording_has_every_part_of_the_picture(scripted) -> None:
    rec, lines, _ = scripted
    cam = bp.pinhole_camera("tracker", "left")
    expected = {cam, f"{cam}/target", f"{cam}/detections", bp.pinhole_camera("tracker", "right"),
                bp.depth("tracker"), f"{bp.ROOM}/walls", f"{bp.ROOM}/obstacles/boxes", f"{bp.ROOM}/obstacles/cylinders",
                bp.body("tracker"), f"{bp.robot_world('tracker')}/pose", f"{bp.robot_world('tracker')}/path",
                f"{bp.robot_world('tracker')}/target_estimate", bp.TARGET_TRUTH, bp.TARGET_PATH,
                f"{bp.body('tracker')}/free_space", bp.tree("tracker"), bp.tree_text("tracker"),
                bp.blackboard("tracker"), bp.log("tracker"), f"{bp.metrics('tracker')}/hamming",
                f"{bp.metrics('tracker')}/iou", f"{bp.metrics('tracker')}/error_m", f"{bp.timing('tracker')}/loop_hz"}
    assert not expected - {e.lstrip("/") for e in rec.entities}, sorted(expected - rec.entities)
    # the tracked box on every tick it existed, coloured by where it came from
    boxes = dict(rec.rows(f"/{cam}/target", "Boxes2D:labels"))
    with_box = [ln["tick"] for ln in lines if ln["target_box"] is not None]
    assert with_box and all(f"target ({lines[k]['target_source']})" in boxes[k] for k in with_box)
    sources = {label for v in boxes.values() for label in v}
    assert {"target (detector)", "target (tracker)", "truth"} <= sources
    # the robot's path: estimate and truth, ending where the robot ended
    path = rec.rows(f"/{bp.robot_world('tracker')}/path", "LineStrips3D:strips")
    est_end = path[-1][1][0][-1]
    assert math.dist(est_end[:2], lines[-1]["robot_pose"][:2]) < 1e-4
    # walls: the room's floor outline
    walls = rec.static(f"/{bp.ROOM}/walls", "LineStrips3D:strips")
    assert [p[:2] for p in walls[0][:4]] == [[0, 0], [8, 0], [8, 6], [0, 6]]
    # scalars equal the trace's
    ham = dict(rec.rows(f"/{bp.metrics('tracker')}/hamming", "Scalars:scalars"))
    assert ham and all(ham[ln["tick"]] == [ln["hamming"]] for ln in lines if ln["hamming"] is not None)
    errs = dict(rec.rows(f"/{bp.metrics('tracker')}/error_m", "Scalars:scalars"))
    some = next(ln for ln in lines if ln["target_est"] is not None)
    assert errs[some["tick"]][0] == pytest.approx(math.dist(some["target_est"], some["target_gt"]))


def test_node_statuses_in_the_recording_match_the_trace_and_the_tree(scripted) -> None:
    rec, lines, capture = scripted
    ids = rec.static(f"/{bp.tree('tracker')}", "GraphNodes:node_ids")
    colours = dict(rec.rows(f"/{bp.tree('tracker')}", "GraphNodes:colors"))
    assert sorted(colours) == [ln["tick"] for ln in lines]
    state: dict[str, dict[str, str]] = {}
    seen = set()
    for ln in lines:
        apply_changes(state, ln["tree"])
        recorded = dict(zip(ids, (STATUS_OF_COLOUR[c] for c in colours[ln["tick"]]), strict=True))
        assert recorded == {p: s["status"] for p, s in state.items()}, ln["tick"]
        assert recorded == capture.statuses[ln["tick"]], ln["tick"]
        seen |= set(recorded.values())
    assert seen == {"SUCCESS", "FAILURE", "RUNNING", "INVALID"}
    edges = rec.static(f"/{bp.tree('tracker')}", "GraphEdges:edges")
    assert len(edges) == len(ids) - 1
    assert capture.text_mismatches == 0


def test_tree_labels_carry_the_feedback_and_the_log_says_what_happened(scripted) -> None:
    rec, lines, _ = scripted
    ids = rec.static(f"/{bp.tree('tracker')}", "GraphNodes:node_ids")
    labels = dict(rec.rows(f"/{bp.tree('tracker')}", "GraphNodes:labels"))
    last = lines[-1]
    state: dict[str, dict[str, str]] = {}
    for ln in lines:
        apply_changes(state, ln["tree"])
    for node_id, label in zip(ids, labels[last["tick"]], strict=True):
        fb = state[node_id]["feedback"]
        assert label.split("\n")[0] == node_id.rsplit("/", 1)[-1]
        assert (fb[:39] in label) if fb else "\n" not in label
    text = rec.rows(f"/{bp.tree_text('tracker')}", "TextDocument:text")[-1][1][0]
    assert "[-] Mission" in text
    log = [(k, txt, lvl) for k, texts in rec.rows(f"/{bp.log('tracker')}", "TextLog:text")
           for txt, lvl in zip(texts, dict(rec.rows(f"/{bp.log('tracker')}", "TextLog:level"))[k], strict=True)]
    changes = [ln for a, ln in zip(lines, lines[1:], strict=False) if a["mode"] != ln["mode"]]
    assert changes and all(any(k == ln["tick"] and f"-> {ln['mode']}" in txt and lvl == "INFO" for k, txt, lvl in log)
                           for ln in changes)
    assert any(lvl == "WARN" and "target coasting" in txt for _, txt, lvl in log)
    board = rec.rows(f"/{bp.blackboard('tracker')}", "TextDocument:text")[LOSE_AT - 2][1][0]
    assert "`target/box`" in board and "TrackStep" in board


def test_the_blueprint_shows_cameras_world_tree_plots_and_log(scripted) -> None:
    views = scripted[0].views()
    assert views["tracker: left"] == ("2D", bp.pinhole_camera("tracker", "left"))
    assert views["tracker: depth"] == ("2D", bp.depth("tracker"))
    assert views["world from above"] == ("3D", bp.WORLD) and views["world 3-D"] == ("3D", bp.WORLD)
    assert views["tracker: tree"] == ("Graph", bp.tree("tracker"))
    assert {v[0] for v in views.values()} >= {"TimeSeries", "TextLog", "TextDocument"}


def test_images_are_jpeg_every_other_tick(scripted) -> None:
    rec, lines, _ = scripted
    blobs = rec.rows(f"/{bp.pinhole_camera('tracker', 'left')}", "EncodedImage:blob")
    assert [k for k, _ in blobs] == [ln["tick"] for ln in lines][::2]
    img = cv2.imdecode(np.frombuffer(bytes(blobs[0][1][0]), np.uint8), cv2.IMREAD_COLOR)
    assert img.shape == (480, 640, 3) and img.std() > 5  # a real picture, not a blank
    assert rec.static(f"/{bp.pinhole_camera('tracker', 'left')}", "EncodedImage:media_type") == ["image/jpeg"]


def test_raw_images_and_a_chosen_decimation(tmp_path) -> None:
    recorder = RerunRecorder(RecorderOptions(path=tmp_path / "raw.rrd", image_format="raw", image_every=5,
                                             depth=False))
    _scripted_run(tmp_path, recorder, ticks=11)
    rec = _Recording(tmp_path / "raw.rrd")
    bufs = rec.rows(f"/{bp.pinhole_camera('tracker', 'left')}", "Image:buffer")
    assert [k for k, _ in bufs] == [0, 5, 10]
    assert len(bufs[0][1][0]) == 640 * 480 * 3
    assert f"/{bp.depth('tracker')}" not in rec.entities


def test_recording_changes_nothing_the_robot_does(scripted, tmp_path) -> None:
    _, recorded, _ = scripted
    plain = _scripted_run(tmp_path, None)
    timing = {"tick_ms", "stage_ms"}
    assert [{k: v for k, v in ln.items() if k not in timing} for ln in plain] == \
        [{k: v for k, v in ln.items() if k not in timing} for ln in recorded]


def test_a_simulated_mission_records_detections_depth_and_free_space(tmp_path) -> None:
    sc = load_scenario("square")
    recorder = RerunRecorder(RecorderOptions(path=tmp_path / "square.rrd"))
    lines: list[dict] = []
    run_mission(sc, mission_config(sc.mission), max_ticks=14, observers=[recorder],
                on_tick=lambda ln, b: lines.extend(ln.values()))
    rec = _Recording(tmp_path / "square.rrd")
    cam = bp.pinhole_camera("tracker", "left")
    dets = dict(rec.rows(f"/{cam}/detections", "Boxes2D:labels"))
    ran = [ln["tick"] for ln in lines if ln["detections"]]
    assert ran and all(len(dets[k]) == lines[k]["detections"] for k in ran)
    assert all(not dets.get(ln["tick"]) for ln in lines if ln["detections"] is None and ln["tick"] in dets)
    depth = rec.rows(f"/{bp.depth('tracker')}", "DepthImage:buffer")
    assert [k for k, _ in depth] == [0, 6, 12] and len(depth[0][1][0]) == 160 * 120 * 2
    mm = np.frombuffer(bytes(depth[0][1][0]), np.uint16)
    assert 500 < np.median(mm[mm > 0]) < 10_000  # millimetres of a room a few metres across
    outline = rec.rows(f"/{bp.body('tracker')}/free_space", "LineStrips3D:strips")
    assert outline and len(outline[0][1][0]) == 2 * 24 + 2
    assert np.allclose(rec.static(f"/{bp.ROOM}/obstacles/boxes", "Boxes3D:half_sizes"), [[0.3, 0.45, 0.6]])
    # the mission's map, live: the occupancy image every map_every ticks, the occupied cells in the world
    occupancy = rec.rows(f"/{bp.robot_map('tracker')}/occupancy", "Image:buffer")
    assert [k for k, _ in occupancy] == [0] and len(occupancy[0][1][0]) == 300 * 300
    cells = rec.rows(f"/{bp.WORLD}/robots/tracker/map", "Points3D:positions")
    assert cells and len(cells[-1][1]) > 0


def test_the_fleet_scenario_records_every_camera_and_the_fusion(tmp_path) -> None:
    sc = load_scenario("tmf_two_robots")
    recorder = RerunRecorder(RecorderOptions(path=tmp_path / "tmf.rrd"))
    lines: list[dict] = []
    run_mission(sc, mission_config(sc.mission), max_ticks=8, observers=[recorder],
                on_tick=lambda ln, b: lines.extend(ln.values()))
    rec = _Recording(tmp_path / "tmf.rrd")
    names = {e.lstrip("/") for e in rec.entities}
    assert {bp.pinhole_camera("stereo_ir", "ir_left"), bp.pinhole_camera("stereo_ir", "ir_right"),
            bp.flat_camera("omni_ir", "omni"), bp.tree("omni_ir"), bp.tree("stereo_ir")} <= names
    if not any(ln.get("fleet_est") for ln in lines):
        pytest.skip("the fleet produced no fused estimate in the first ticks")
    assert f"{bp.robot_world('stereo_ir')}/fleet/estimate" in names
    ray_rows = rec.rows(f"/{bp.robot_world('stereo_ir')}/fleet/rays", "LineStrips3D:strips")
    with_rays = [ln for ln in lines if ln["robot"] == "stereo_ir" and ln.get("fleet_rays")]
    assert with_rays and len(dict(ray_rows)[with_rays[-1]["tick"]]) == len(with_rays[-1]["fleet_rays"])
    views = rec.views()
    assert views["omni_ir: omni"] == ("2D", bp.flat_camera("omni_ir", "omni"))


def test_run_options_are_parsed_and_bad_ones_refused_in_one_line(tmp_path, capsys) -> None:
    args = _parser().parse_args(["run", "square", "--serve"])
    assert args.serve == "" and args.record is None and args.record_images == "jpeg"
    args = _parser().parse_args(["run", "square", "--serve", "10.0.0.5:9876", "--record", "a.rrd",
                                 "--record-every", "3", "--record-images", "raw"])
    (recorder,) = observers(args)
    o = recorder.options
    assert (o.serve, o.path, o.image_every, o.image_format) == ("10.0.0.5:9876", Path("a.rrd"), 3, "raw")
    assert observers(_parser().parse_args(["run", "square"])) == []
    assert main(["run", "square", "--max-ticks", "1", "--quiet", "--serve", "no viewer here"]) == 2
    err = capsys.readouterr().err
    assert "bad viewer address 'no viewer here'" in err and "Traceback" not in err
    assert main(["run", "square", "--max-ticks", "1", "--quiet", "--record", str(tmp_path / "r.rrd"),
                 "--record-every", "0"]) == 2
    assert "--record-every must be at least 1" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        _parser().parse_args(["run", "square", "--record", "run.txt"])
    assert "must end in .rrd" in capsys.readouterr().err


def test_viewer_addresses() -> None:
    assert viewer_url("robot-pc.local:9876") == "rerun+http://robot-pc.local:9876/proxy"
    assert viewer_url("rerun+http://10.0.0.5:9876/proxy") == "rerun+http://10.0.0.5:9876/proxy"
    for bad in ("", "9876", "http://10.0.0.5:9876", "rerun+http://", "host:port"):
        with pytest.raises(RecorderError, match="bad viewer address"):
            viewer_url(bad)
    with pytest.raises(RecorderError, match="needs a file"):
        RecorderOptions()
    with pytest.raises(RecorderError, match="JPEG quality"):
        RecorderOptions(path=Path("x.rrd"), jpeg_quality=0)


@settings(max_examples=200, deadline=None)
@given(a=st.floats(1e-6, 10.0), c=st.floats(1e-6, 10.0), rho=st.floats(-0.99, 0.99))
def test_ellipse_axes_agree_with_the_closed_form(a: float, c: float, rho: float) -> None:
    b = rho * math.sqrt(a * c)
    major, minor, angle = ellipse_axes([[a, b], [b, c]])
    # independent reference: the eigenvalues of a symmetric 2x2 matrix in closed form
    mean, half = 0.5 * (a + c), math.sqrt((0.5 * (a - c)) ** 2 + b * b)
    assert major == pytest.approx(2 * math.sqrt(mean + half), rel=1e-6, abs=1e-9)
    assert minor == pytest.approx(2 * math.sqrt(max(mean - half, 0.0)), rel=1e-4, abs=1e-6)
    if half > 1e-6 * mean:  # the axis is defined: the major axis is an eigenvector of the largest eigenvalue
        v = np.array([math.cos(angle), math.sin(angle)])
        assert np.allclose(np.array([[a, b], [b, c]]) @ v, (mean + half) * v, atol=1e-6 * (mean + half))


def test_tree_layout_never_crosses_edges_and_puts_depth_down() -> None:
    sc = _scenario()
    from app.robot_runner import build_context, make_robot_run
    from sim_fixtures.simulator import Simulator

    py_trees.blackboard.Blackboard.clear()
    cfg = mission_config(SETTINGS)
    det = ScriptedDetector(label="robot")
    run = make_robot_run(build_context("tracker", Simulator(sc).camera_infos()["tracker"]["left"], cfg, "robot",
                                       (1.5, 3.0, 0.0), det, lambda: ScriptedTracker(det)))
    layout = tree_layout(run.tree.root, dx=100.0, dy=50.0)
    pos = dict(zip(layout.ids, layout.positions.tolist(), strict=True))
    assert all(pos[i][1] == 50.0 * d for i, d in zip(layout.ids, layout.depths, strict=True))
    leaves = [i for i in layout.ids if not any(p == i for p, _ in layout.edges)]
    assert sorted(pos[i][0] for i in leaves) == [100.0 * k for k in range(len(leaves))]
    children: dict[str, list[str]] = {}
    for p, c in layout.edges:
        children.setdefault(p, []).append(c)
    for p, cs in children.items():  # a parent over its children, and sibling subtrees side by side in order
        xs = [pos[c][0] for c in cs]
        assert xs == sorted(xs) and xs[0] <= pos[p][0] <= xs[-1]


def test_free_space_outline_follows_the_sector_ranges() -> None:
    bearings = np.radians([-10.0, 0.0, 10.0])
    fs = FreeSpace(bearings_rad=bearings, ranges_m=np.array([1.0, np.inf, 0.0]), half_width_rad=math.radians(5),
                   unknown=np.array([False, False, True]), max_range_m=4.0, robot_radius_m=0.19)
    pts = free_space_outline(fs)
    assert pts.shape == (8, 3) and np.allclose(pts[0], [0, 0, 0.05]) and np.allclose(pts[-1], [0, 0, 0.05])
    radii = np.hypot(pts[1:-1, 0], pts[1:-1, 1])
    assert np.allclose(radii, [1.0, 1.0, 4.0, 4.0, 0.3, 0.3], atol=1e-5)  # unknown: pulled in, never free
    angles = np.degrees(np.arctan2(pts[1:-1, 1], pts[1:-1, 0]))
    assert np.allclose(angles, [-15, -5, -5, 5, 5, 15], atol=1e-4)
