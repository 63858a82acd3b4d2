"""``target-tracker map``: a short warehouse run writes every file, scores its map against the truth, and a
robot looking at a person and a hot box puts both in the objects layer where they are."""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import cv2
import numpy as np
import pytest

from app.cli import main
from app.map_command import WaypointFollower, build_map, default_grid
from perception.mapping.io import read_occupancy, read_temperature
from sim_fixtures.builder import box, build_scenario, human, tracker
from sim_fixtures.scenario import load_scenario

TICKS = 150


def _cli(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def warehouse_run(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("map") / "warehouse"
    code, stdout, stderr = _cli("map", "warehouse", "--out", str(out), "--max-ticks", str(TICKS), "--quiet", "--json",
                                "--record", str(out.parent / "map.rrd"))
    assert code == 0, stderr
    return out, json.loads(stdout)


def test_map_command_writes_every_file(warehouse_run) -> None:
    out, summary = warehouse_run
    names = {"map.pgm", "map.yaml", "temperature.png", "temperature_latest.png", "temperature.yaml", "objects.json",
             "overview.png", "summary.json"}
    assert names <= {p.name for p in out.iterdir()}
    classes, meta = read_occupancy(out / "map.yaml")
    assert meta["mode"] == "trinary" and meta["resolution"] == 0.05
    assert classes.shape == default_grid(load_scenario("warehouse")).shape
    temps, tmeta = read_temperature(out / "temperature.yaml")
    assert temps.shape == classes.shape and tmeta["cells_seen"] == int(np.isfinite(temps).sum()) > 100
    objects = json.loads((out / "objects.json").read_text())
    assert objects["frame"] == "map" and isinstance(objects["objects"], list)
    assert json.loads((out / "summary.json").read_text())["ticks"] == summary["ticks"] == TICKS


def test_map_recording_holds_the_layers_as_they_grow(warehouse_run) -> None:
    from rerun.chunk import RrdReader

    chunks = RrdReader(warehouse_run[0].parent / "map.rrd").store().stream().to_chunks()
    entities = {c.entity_path for c in chunks}
    for part in ("occupancy", "temperature", "objects", "objects_world"):
        assert f"/world/map/{part}" in entities
    assert {"/world/robot", "/world/robot_path", "/robot/thermal"} <= entities
    ticks = sorted({t for c in chunks if c.entity_path == "/world/map/occupancy"
                    for t in c.to_record_batch().column("tick").to_pylist()})
    assert ticks[:3] == [0, 10, 20] and len(ticks) == TICKS // 10  # updated live, every 10 ticks


def test_overview_png_is_not_blank(warehouse_run) -> None:
    out, _ = warehouse_run
    img = cv2.imread(str(out / "overview.png"))
    assert img is not None and img.shape[0] > 400 and img.shape[1] > 700
    assert img.std() > 30
    walls = np.all(img < 40, axis=2).mean()
    path = np.all(np.abs(img.astype(int) - (200, 110, 20)) < 30, axis=2).sum()  # the robot's path, BGR
    hatched = np.all(np.abs(img.astype(int) - 200) < 3, axis=2).mean()  # unexplored grey
    assert 0.005 < walls < 0.3 and path > 100 and hatched > 0.05


def test_short_warehouse_map_is_accurate(warehouse_run) -> None:
    _, s = warehouse_run
    acc = s["accuracy"]
    assert acc["cell_accuracy"] > 0.98  # of the cells it has classified
    assert acc["free_accuracy"] > 0.98
    assert acc["occupied_precision_1cell"] > 0.97
    assert acc["coverage"] > 0.3  # 15 s along the first aisle already sees a third of the room
    assert s["pose_error_mapped"]["mean_m"] < 0.05
    assert s["objects"]["false_objects"] == []


def test_map_command_refuses_bad_input(tmp_path) -> None:
    code, _, err = _cli("map", "no_such_scenario", "--out", str(tmp_path))
    assert code == 2 and "no scenario file" in err
    code, _, err = _cli("map", "square", "--out", str(tmp_path), "--quiet")
    assert code == 2 and "has no robot with a laser" in err
    err = io.StringIO()
    with contextlib.redirect_stderr(err), pytest.raises(SystemExit) as exc:  # argparse: usage and one line
        main(["map", "warehouse", "--out", str(tmp_path), "--max-ticks", "0"])
    assert exc.value.code == 2 and "--max-ticks" in err.getvalue()
    code, _, err = _cli("map", "warehouse", "--out", str(tmp_path), "--robot", "nobody", "--quiet")
    assert code == 2 and "no robot 'nobody'" in err


def test_person_and_hot_box_are_placed_where_they_are() -> None:
    sc = build_scenario(target=human([(6.0, 3.3)]), robots=[tracker((1.0, 3.0, 0.0), sensors=("laser", "thermal"))],
                        obstacles=[box((5.5, 2.0), (0.4, 0.6, 0.9), temperature_c=70.0, name="heater")],
                        duration_s=1.5, dt_s=0.1, size_m=(8.0, 6.0))
    res = build_map(sc, progress=False)
    objs = res["mapper"].objects
    (person,) = objs.of_label("person")
    assert math.hypot(person.x - 6.0, person.y - 3.3) < 0.2  # the legs' mean sits within the 0.25 m body
    assert person.count >= 3 and 28.0 < person.temperature_c < 36.0
    (spot,) = objs.of_label("hot_spot")
    assert math.hypot(spot.x - 5.5, spot.y - 2.0) < 0.45 and spot.temperature_c == pytest.approx(70.0, abs=2.0)
    heater = res["summary"]["temperature"]["hot_obstacles"]["heater"]
    assert heater["layer_max_c"] == pytest.approx(70.0, abs=2.0)


def test_waypoint_follower_drives_then_turns_then_stops() -> None:
    f = WaypointFollower([(1.0, 0.0), (1.0, 0.0, math.pi / 2)], speed_mps=0.4)
    vx, vy, wz = f.command((0.0, 0.0, 0.0))
    assert vx == pytest.approx(0.4) and abs(vy) < 1e-9 and abs(wz) < 1e-9
    vx, vy, wz = f.command((0.5, 0.0, math.pi / 2))  # body turned left: the goal is to its right...
    assert vy == pytest.approx(-0.4 * 0.3) and abs(vx) < 1e-9 and wz < 0  # ...slowly, turning back to face it
    vx, vy, wz = f.command((1.0, 0.0, 0.0))  # first waypoint reached: turn on the spot
    assert f.index == 1 and wz > 0 and math.hypot(vx, vy) < 1e-9
    assert f.command((1.0, 0.0, math.pi / 2)) == (0.0, 0.0, 0.0) and f.done
