"""Scenario validation: every problem family gives one line naming the key path and what is wrong."""

from __future__ import annotations

import copy
import math
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sim_fixtures.validate import problems, problems_in_file

try:
    from sim_fixtures.scenario import Scenario, scenario_from_dict
except ImportError:  # pragma: no cover - another part of the tree not ready yet
    scenario_from_dict = None


def minimal() -> dict[str, Any]:
    return {
        "name": "minimal",
        "seed": 7,
        "duration_s": 10.0,
        "dt_s": 0.05,
        "world": {"size_m": [8.0, 6.0]},
        "target": {"kind": "human", "waypoints_m": [[1.0, 1.0], [7.0, 5.0]]},
        "robots": [{"name": "tracker", "start_pose": [1.0, 3.0, 0.0]}],
    }


def full() -> dict[str, Any]:
    raw = minimal()
    raw["description"] = "every optional key once"
    raw["world"].update({
        "wall_height_m": 2.6, "ambient_c": 20, "floor_texture": "wood", "wall_texture": "brick",
        "lighting": {"brightness": 1.2, "variation": 0.1, "light_azimuth_deg": 30, "light_elevation_deg": 50},
        "obstacles": [
            {"kind": "box", "center_m": [5.0, 1.0], "size_m": [1.0, 0.5, 0.8], "yaw_deg": 30, "color": [200, 10, 10],
             "temperature_c": 45.0, "name": "radiator"},
            {"kind": "cylinder", "center_m": [6.0, 4.0], "size_m": [0.3, 1.0]},
        ],
    })
    raw["target"].update({"kind": "robot", "speed_mps": 0.4, "loop": False, "pause_s": 1, "start_delay_s": 2,
                          "height_m": 1.0, "color": [0, 0, 255], "name": "quarry",
                          "pause_turn_deg": [10, -20.5]})
    raw["bystanders"] = [{"kind": "human", "waypoints_m": [[2.0, 2.0]]}]
    raw["robots"].append({
        "name": "helper", "start_pose": [3.0, 5.0, math.pi], "sensors": ["stereo_ir", "omni_ir"],
        "stereo_ir": {"hfov_deg": 60, "max_range_m": 18.0}, "omni_ir": {"xi": 0.9, "elevation_deg": [-50, 20]},
        "noise": {"wheel_slip": 0.0, "marker_rate_hz": 5}, "radius_m": 0.25,
        "commands": [[0.0, 0.1, 0.0, 0.0], [2.0, 0.0, 0.0, 0.2], [2.0, 0.0, 0.0, 0.0]],
    })
    return raw


def only(raw: Any) -> str:
    found = problems(raw)
    assert len(found) == 1, found
    return found[0]


def with_(**changes: Any) -> dict[str, Any]:
    raw = minimal()
    raw.update(changes)
    return raw


# ------------------------------------------------------------------------------------------ valid


@pytest.mark.parametrize("make", [minimal, full])
def test_valid_scenarios_have_no_problems_and_build(make):
    raw = make()
    assert problems(raw) == []
    if scenario_from_dict is None:
        pytest.skip("sim_fixtures.scenario not importable yet")
    sc = scenario_from_dict(copy.deepcopy(raw))
    assert isinstance(sc, Scenario)
    assert sc.robots[0].name == "tracker"
    assert sc.world.size_m == (8.0, 6.0)


def test_pause_turn_out_of_range_is_named():
    raw = minimal()
    raw["target"]["pause_turn_deg"] = [10, 200]
    assert only(raw).startswith("target.pause_turn_deg[1]:")


def test_ints_accepted_where_numbers_expected():
    assert problems(with_(duration_s=10, dt_s=1, world={"size_m": [8, 6]})) == []


# ----------------------------------------------------------------------------------- unknown keys


def test_unknown_key_top_level_with_suggestion():
    assert only(with_(duraton_s=5)) == "duraton_s: unknown key (did you mean 'duration_s'?)"


def test_unknown_key_without_close_match_lists_known_keys():
    msg = only(with_(zzz=1))
    assert msg.startswith("zzz: unknown key (known keys here: ")
    assert "duration_s" in msg


def test_unknown_key_in_world():
    raw = minimal()
    raw["world"]["wall_heigth_m"] = 3
    assert only(raw) == "world.wall_heigth_m: unknown key (did you mean 'wall_height_m'?)"


def test_unknown_key_in_obstacle():
    raw = minimal()
    raw["world"]["obstacles"] = [
        {"kind": "box", "center_m": [6.0, 1.0], "size_m": [1, 1, 1]},
        {"kind": "box", "center_m": [6.0, 4.0], "size_m": [1, 1, 1], "colour": [1, 2, 3]},
    ]
    assert only(raw) == "world.obstacles[1].colour: unknown key (did you mean 'color'?)"


def test_unknown_key_in_lighting():
    raw = minimal()
    raw["world"]["lighting"] = {"brightnes": 1.0}
    assert only(raw) == "world.lighting.brightnes: unknown key (did you mean 'brightness'?)"


def test_unknown_key_in_robot():
    raw = minimal()
    raw["robots"][0]["sensor"] = ["stereo"]
    assert only(raw) == "robots[0].sensor: unknown key (did you mean 'sensors'?)"


def test_cameras_field_is_not_a_toml_key():
    raw = minimal()
    raw["robots"][0]["cameras"] = {}
    assert only(raw).startswith("robots[0].cameras: unknown key")


def test_unknown_key_in_camera_override():
    raw = minimal()
    raw["robots"][0]["stereo"] = {"hfov": 70}
    assert only(raw) == "robots[0].stereo.hfov: unknown key (did you mean 'hfov_deg'?)"


def test_unknown_key_in_noise():
    raw = minimal()
    raw["robots"][0]["noise"] = {"gyro_bias": 0.1}
    assert only(raw) == "robots[0].noise.gyro_bias: unknown key (did you mean 'gyro_bias_rps'?)"


# ------------------------------------------------------------------------------------ missing keys


@pytest.mark.parametrize("key", ["name", "seed", "duration_s", "dt_s", "world", "target", "robots"])
def test_missing_required_top_level_key(key):
    raw = minimal()
    del raw[key]
    assert only(raw).startswith(f"{key}: missing required key")


@pytest.mark.parametrize(("table", "key"), [
    ("world", "size_m"), ("target", "kind"), ("target", "waypoints_m"),
])
def test_missing_required_nested_key(table, key):
    raw = minimal()
    del raw[table][key]
    assert only(raw).startswith(f"{table}.{key}: missing required key")


def test_missing_robot_start_pose_and_obstacle_keys():
    raw = minimal()
    del raw["robots"][0]["start_pose"]
    raw["world"]["obstacles"] = [{"kind": "box"}]
    found = problems(raw)
    assert "robots[0].start_pose: missing required key ([x, y, theta] in metres and radians)" in found
    assert any(p.startswith("world.obstacles[0].center_m: missing required key") for p in found)
    assert any(p.startswith("world.obstacles[0].size_m: missing required key") for p in found)
    assert len(found) == 3


# -------------------------------------------------------------------------------------- wrong types


def test_string_for_number():
    assert only(with_(duration_s="10")) == "duration_s: expected a number, got a string ('10')"


def test_bool_for_number():
    assert only(with_(dt_s=True)) == "dt_s: expected a number, got a boolean (true)"


def test_float_seed():
    assert only(with_(seed=1.5)) == "seed: expected an integer, got a float (1.5)"
    assert only(with_(seed=3.0)) == "seed: expected an integer, got a float (3.0)"


def test_string_for_list():
    raw = minimal()
    raw["world"]["size_m"] = "8x6"
    msg = only(raw)
    assert msg.startswith("world.size_m: expected room size [sx, sy] in metres (2 numbers), got a string")


def test_wrong_type_inside_pair_names_the_element():
    raw = minimal()
    raw["target"]["waypoints_m"][1] = [7.0, "5"]
    assert only(raw) == "target.waypoints_m[1][1]: expected a number, got a string ('5')"


def test_wrong_type_for_bool_and_color():
    raw = minimal()
    raw["target"]["loop"] = "yes"
    raw["target"]["color"] = [255, 0, 300]
    found = problems(raw)
    assert "target.loop: expected true or false, got a string ('yes')" in found
    assert any(p.startswith("target.color[2]: must be between 0 and 255") for p in found)


def test_seed_range_and_bool():
    assert only(with_(seed=-1)) == "seed: must be >= 0 (got -1); random seeds are non-negative"
    assert only(with_(seed=True)) == "seed: expected an integer, got a boolean (true)"


def test_huge_numbers_do_not_crash_geometry():
    raw = minimal()
    raw["robots"][0]["start_pose"] = [10**400, 3, 0]
    assert only(raw).startswith("robots[0].start_pose[0]: ") and "implausibly large" in only(raw)


@pytest.mark.parametrize(("cls", "where"), [
    ("Lighting", ("world", "lighting")), ("RobotNoise", ("robots", 0, "noise")),
    ("CameraSpec", ("robots", 0, "stereo")),
])
def test_every_dataclass_field_is_a_known_key(cls, where):
    import dataclasses

    import sim_fixtures.scenario as sc

    raw = minimal()
    node = raw
    for step in where[:-1]:
        node = node[step]
    node[where[-1]] = table = {}
    for f in dataclasses.fields(getattr(sc, cls)):
        table[f.name] = "?"
    assert not any("unknown key" in p for p in problems(raw))


def test_nan_is_refused():
    assert only(with_(duration_s=float("nan"))) == "duration_s: must be a finite number (got nan)"


# ---------------------------------------------------------------------------------- ranges, timing


@pytest.mark.parametrize("key", ["duration_s", "dt_s"])
@pytest.mark.parametrize("value", [0, -3, 0.0])
def test_non_positive_duration_and_dt(key, value):
    assert only(with_(**{key: value})) == f"{key}: must be > 0 s (got {value!r})"


def test_dt_longer_than_duration():
    msg = only(with_(duration_s=1.0, dt_s=2))
    assert msg.startswith("dt_s: ")
    assert "longer than duration_s" in msg and "2 s" in msg and "1.0 s" in msg


def test_actor_ranges():
    raw = minimal()
    raw["target"].update({"speed_mps": 0, "pause_s": -1, "height_m": 3.0, "kind": "dog"})
    found = problems(raw)
    assert "target.speed_mps: must be > 0 (got 0)" in found
    assert "target.pause_s: must be >= 0 (got -1)" in found
    assert "target.height_m: must be between 0.5 and 2.5 m (got 3.0)" in found
    assert any(p.startswith("target.kind: unknown actor kind 'dog'") for p in found)
    assert len(found) == 4


def test_empty_waypoints_and_robots():
    raw = minimal()
    raw["target"]["waypoints_m"] = []
    raw["robots"] = []
    found = problems(raw)
    assert any(p.startswith("target.waypoints_m: needs at least 1") for p in found)
    assert any(p.startswith("robots: needs at least 1") for p in found)


def test_texture_choices():
    raw = minimal()
    raw["world"]["floor_texture"] = "tile"
    raw["world"]["wall_texture"] = "wood"
    found = problems(raw)
    assert any(p.startswith("world.floor_texture: unknown floor texture 'tile'") and "did you mean 'tiles'" in p
               for p in found)
    assert any(p.startswith("world.wall_texture: unknown wall texture 'wood'") for p in found)


def test_noise_ranges():
    raw = minimal()
    raw["robots"][0]["noise"] = {"wheel_slip": -0.1, "marker_rate_hz": 0}
    found = problems(raw)
    assert "robots[0].noise.wheel_slip: must be >= 0 (got -0.1)" in found
    assert "robots[0].noise.marker_rate_hz: must be > 0 (got 0)" in found


def test_commands_must_be_time_ordered():
    raw = minimal()
    raw["robots"][0]["commands"] = [[0, 0.1, 0, 0], [2.0, 0, 0, 0], [1.0, 0, 0, 0], [3, 0, 0]]
    found = problems(raw)
    assert any(p.startswith("robots[0].commands[2]: command time 1.0 s is earlier than") for p in found)
    assert any(p.startswith("robots[0].commands[3]: expected a command [t_s, vx, vy, wz]") for p in found)
    assert len(found) == 2


def test_camera_override_values():
    raw = minimal()
    raw["robots"][0]["stereo"] = {"width": 640.0, "min_range_m": 20.0, "motion_blur": 1}
    found = problems(raw)
    assert "robots[0].stereo.width: expected an integer, got a float (640.0)" in found
    assert "robots[0].stereo.motion_blur: expected true or false, got an integer (1)" in found
    assert any(p.startswith("robots[0].stereo: min_range_m (20.0) must be below max_range_m") for p in found)


# ---------------------------------------------------------------------------------------- geometry


def test_waypoint_outside_world():
    raw = minimal()
    raw["target"]["waypoints_m"] = [[1.0, 1.0], [2.0, 2.0], [9.5, 1.0]]
    assert only(raw) == "target.waypoints_m[2]: [9.5, 1.0] is outside the world [0, 8] x [0, 6]"


def test_bystander_waypoint_outside_world():
    raw = with_(bystanders=[{"kind": "human", "waypoints_m": [[1, -0.5]]}])
    assert only(raw) == "bystanders[0].waypoints_m[0]: [1.0, -0.5] is outside the world [0, 8] x [0, 6]"


def test_robot_start_outside_world():
    raw = minimal()
    raw["robots"][0]["start_pose"] = [8.5, 3.0, 0.0]
    msg = only(raw)
    assert msg.startswith("robots[0].start_pose: robot 'tracker' starts at [8.5, 3.0], outside the world")


def test_robot_footprint_crosses_wall():
    raw = minimal()
    raw["robots"][0]["start_pose"] = [0.1, 3.0, 0.0]
    msg = only(raw)
    assert msg.startswith("robots[0].start_pose: robot 'tracker'")
    assert "crosses the walls" in msg and "0.19 m" in msg
    raw["robots"][0]["radius_m"] = 0.1
    assert problems(raw) == []


def test_obstacle_outside_world():
    raw = minimal()
    raw["world"]["obstacles"] = [
        {"kind": "box", "center_m": [10.0, 3.0], "size_m": [1, 1, 1]},
        {"kind": "cylinder", "center_m": [7.9, 3.0], "size_m": [0.5, 1]},
    ]
    found = problems(raw)
    assert "world.obstacles[0].center_m: [10.0, 3.0] is outside the world [0, 8] x [0, 6]" in found
    assert any(p.startswith("world.obstacles[1]: the cylinder footprint") and "outside the world" in p
               for p in found)
    assert len(found) == 2


def test_obstacle_size_depends_on_kind():
    raw = minimal()
    raw["world"]["obstacles"] = [
        {"kind": "box", "center_m": [5.0, 3.0], "size_m": [1, 1]},
        {"kind": "cylinder", "center_m": [6.0, 3.0], "size_m": [0.3, -1]},
    ]
    found = problems(raw)
    assert any(p.startswith("world.obstacles[0].size_m: expected box size [sx, sy, sz]") for p in found)
    assert "world.obstacles[1].size_m[1]: must be > 0 (got -1)" in found
    assert len(found) == 2


def test_robot_inside_box():
    raw = minimal()
    raw["world"]["obstacles"] = [
        {"kind": "cylinder", "center_m": [6.0, 5.0], "size_m": [0.3, 1.0]},
        {"kind": "box", "center_m": [2.0, 3.0], "size_m": [1.0, 1.0, 1.0]},
    ]
    raw["robots"][0]["start_pose"] = [2.6, 3.0, 0.0]  # 0.1 m from the box face, radius 0.19
    msg = only(raw)
    assert msg.startswith("robots[0].start_pose: robot 'tracker' starts inside obstacle 1 (box at [2.0, 3.0])")
    raw["robots"][0]["start_pose"] = [2.7, 3.0, 0.0]  # 0.2 m clear
    assert problems(raw) == []


def rotated_box_scenario(x: float, y: float) -> dict[str, Any]:
    raw = minimal()
    # A 4 m x 0.4 m wall piece turned 45 degrees: its axis-aligned bounding box is ~3.1 m square.
    raw["world"]["obstacles"] = [{"kind": "box", "center_m": [3.0, 3.0], "size_m": [4.0, 0.4, 1.0], "yaw_deg": 45}]
    raw["robots"][0]["start_pose"] = [x, y, 0.0]
    return raw


def test_robot_inside_rotated_box_that_the_unrotated_box_misses():
    # (4.2, 4.2) lies on the wall's long axis; the unrotated box spans y 2.8..3.2 only.
    msg = only(rotated_box_scenario(4.2, 4.2))
    assert msg.startswith("robots[0].start_pose: robot 'tracker' starts inside obstacle 0 (box at [3.0, 3.0])")


def test_robot_clear_of_rotated_box_although_inside_its_bounding_box():
    # (4.2, 1.8) is inside the rotated box's axis-aligned bounds but 1.5 m from the wall itself.
    assert problems(rotated_box_scenario(4.2, 1.8)) == []


def test_robot_inside_cylinder():
    raw = minimal()
    raw["world"]["obstacles"] = [{"kind": "cylinder", "center_m": [4.0, 3.0], "size_m": [0.5, 1.0], "name": "bin"}]
    raw["robots"][0]["start_pose"] = [4.6, 3.0, 0.0]  # 0.1 m from the surface
    msg = only(raw)
    assert msg.startswith("robots[0].start_pose: robot 'tracker' starts inside obstacle 0 'bin' "
                          "(cylinder at [4.0, 3.0])")
    raw["robots"][0]["start_pose"] = [4.0 + 0.5 + 0.2, 3.0, 0.0]
    assert problems(raw) == []


def test_robots_overlapping_each_other():
    raw = minimal()
    raw["robots"].append({"name": "helper", "start_pose": [1.3, 3.0, 0.0]})
    msg = only(raw)
    assert msg.startswith("robots[1].start_pose: robot 'helper' overlaps robot 'tracker' (robots[0])")
    raw["robots"][1]["start_pose"] = [1.4, 3.0, 0.0]
    assert problems(raw) == []


# ------------------------------------------------------------------------------------------ robots


def test_duplicate_robot_names():
    raw = minimal()
    raw["robots"].append({"name": "tracker", "start_pose": [5.0, 3.0, 0.0]})
    msg = only(raw)
    assert msg.startswith("robots[1].name: duplicate robot name 'tracker' (also used by robots[0])")


def test_unknown_sensor_with_suggestion():
    raw = minimal()
    raw["robots"][0]["sensors"] = ["stereo", "omni-ir"]
    msg = only(raw)
    assert msg.startswith("robots[0].sensors[1]: unknown sensor 'omni-ir'")
    assert "did you mean 'omni_ir'" in msg


def test_duplicate_sensor():
    raw = minimal()
    raw["robots"][0]["sensors"] = ["stereo", "stereo"]
    assert only(raw) == "robots[0].sensors[1]: sensor 'stereo' is listed twice (also robots[0].sensors[0])"


def test_override_for_unlisted_sensor():
    raw = minimal()
    raw["robots"][0]["sensors"] = ["stereo"]
    raw["robots"][0]["omni_ir"] = {"xi": 0.9}
    msg = only(raw)
    assert msg.startswith("robots[0].omni_ir: settings for the 'omni_ir' camera, but this robot's sensors are")
    assert "add 'omni_ir' to sensors" in msg


def test_override_for_default_sensor_is_fine():
    raw = minimal()
    raw["robots"][0]["stereo"] = {"hfov_deg": 100}
    assert problems(raw) == []


# ---------------------------------------------------------------------------- garbage, many at once


@pytest.mark.parametrize("raw", [[], None, "name = 'x'", 3, {"world": []}, {"robots": "tracker"},
                                 {"robots": [1, None, []]}, {"world": {"obstacles": 5}},
                                 {"world": {"size_m": [8, 6], "obstacles": [5, {"kind": 3, "size_m": "big"}]}},
                                 {1: 2}, {"target": {"waypoints_m": [[1], "a", [1, 2, 3]]}}])
def test_garbage_never_raises(raw):
    found = problems(raw)
    assert found and all(isinstance(p, str) and p for p in found)


def test_not_a_dict():
    assert only([]).startswith("scenario: expected a table of scenario keys")


def test_obstacles_not_a_list_does_not_cascade():
    raw = minimal()
    raw["world"]["obstacles"] = {"kind": "box"}
    assert only(raw).startswith("world.obstacles: expected an array of obstacle tables")


def test_wrong_subtree_type_is_reported_once():
    raw = minimal()
    raw["robots"][0] = "tracker"
    raw["world"] = [8, 6]
    found = problems(raw)
    assert found == [
        "world: expected a [world] table, got an array of 2 items ([8, 6])",
        "robots[0]: expected a [[robots]] table with name and start_pose, got a string ('tracker')",
    ]


_json = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
    lambda kids: st.lists(kids, max_size=4) | st.dictionaries(st.sampled_from(
        ["name", "world", "robots", "target", "size_m", "obstacles", "kind", "center_m", "start_pose",
         "waypoints_m", "sensors", "stereo", "commands", "radius_m", "bystanders", "x"]), kids, max_size=5),
    max_leaves=20,
)


@settings(max_examples=300, deadline=None)
@given(_json)
def test_fuzz_never_raises(raw):
    found = problems(raw)
    assert all(isinstance(p, str) for p in found)
    assert not any("validator failed" in p for p in found)


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(["world", "target", "robots"]), _json)
def test_fuzz_subtree_of_valid_scenario_never_raises(key, value):
    raw = minimal()
    if key == "robots":
        raw["robots"][0]["start_pose"] = value
    else:
        raw[key] = {"size_m": [8, 6], "obstacles": [value]} if key == "world" else value
    found = problems(raw)
    assert not any("validator failed" in p for p in found)


def test_several_independent_problems_reported_together():
    raw = minimal()
    raw["duration_s"] = -3
    raw["colour"] = "red"
    raw["world"]["obstacles"] = [{"kind": "sphere", "center_m": [3.0, 3.0], "size_m": [1.0]}]
    raw["target"]["waypoints_m"].append([9.5, 1.0])
    raw["robots"][0]["sensors"] = ["lidar"]
    raw["robots"].append({"name": "tracker", "start_pose": [7.0, 1.0, 0.0]})
    found = problems(raw)
    prefixes = ["duration_s: must be > 0 s (got -3)", "colour: unknown key",
                "world.obstacles[0].kind: unknown obstacle", "target.waypoints_m[2]: [9.5, 1.0] is outside",
                "robots[0].sensors[0]: unknown sensor 'lidar'",
                "robots[1].name: duplicate robot name"]
    for pre in prefixes:
        assert any(p.startswith(pre) for p in found), (pre, found)
    assert len(found) == len(prefixes), found


def test_scenario_from_dict_refuses_with_every_problem():
    if scenario_from_dict is None:
        pytest.skip("sim_fixtures.scenario not importable yet")
    from sim_fixtures.scenario import ScenarioError

    with pytest.raises(ScenarioError) as info:
        scenario_from_dict(with_(duration_s=-3, seed=1.5))
    assert "duration_s: must be > 0 s (got -3)" in info.value.problems
    assert "seed: expected an integer, got a float (1.5)" in info.value.problems


# -------------------------------------------------------------------------------------------- files


def test_problems_in_file_valid(tmp_path):
    p = tmp_path / "ok.toml"
    p.write_text('name = "ok"\nseed = 1\nduration_s = 5\ndt_s = 0.1\n[world]\nsize_m = [8, 6]\n'
                 '[target]\nkind = "human"\nwaypoints_m = [[1, 1]]\n[[robots]]\nname = "r"\nstart_pose = [2, 2, 0]\n')
    assert problems_in_file(p) == []


def test_problems_in_file_syntax_error(tmp_path):
    p = tmp_path / "bad.toml"
    p.write_text('name = "bad"\nseed = 1\nduration_s = = 5\n')
    (msg,) = problems_in_file(p)
    assert msg.startswith(f"{p}: not valid TOML: ")
    assert "line 3" in msg and "column" in msg


def test_problems_in_file_missing(tmp_path):
    p = tmp_path / "nope.toml"
    assert problems_in_file(p) == [f"{p}: no such scenario file"]


def test_problems_in_file_reports_content_problems(tmp_path):
    p = tmp_path / "neg.toml"
    p.write_text('name = "neg"\nseed = 1\nduration_s = -3\ndt_s = 0.1\n[world]\nsize_m = [8, 6]\n'
                 '[target]\nkind = "human"\nwaypoints_m = [[1, 1]]\n[[robots]]\nname = "r"\nstart_pose = [2, 2, 0]\n')
    assert problems_in_file(str(p)) == ["duration_s: must be > 0 s (got -3)"]


@pytest.mark.parametrize("value", [0, 2.5, 17, "4", True])
def test_column_supersample_must_be_a_small_whole_number(value):
    raw = minimal()
    raw["robots"][0]["sensors"] = ["omni_ir"]
    raw["robots"][0]["omni_ir"] = {"column_supersample": value}
    assert only(raw).startswith("robots[0].omni_ir.column_supersample:")


def test_column_supersample_changes_the_ring_image_at_edges_only():
    """Supersampling averages each column's samples: the ring image keeps its size and differs from one sample per
    column only where an edge crosses a column (the person, the robot, the walls' corners)."""

    import numpy as np

    from sim_fixtures.scenario import load_scenario, with_column_supersample
    from sim_fixtures.simulator import Simulator

    sc = load_scenario("tmf_two_robots")

    def ring(k: int) -> np.ndarray:
        return Simulator(with_column_supersample(sc, k)).reset()["omni_ir"].images["omni"]

    one, four = ring(1), ring(4)
    assert one.shape == four.shape
    diff = np.abs(one.astype(int) - four.astype(int))
    assert 0.0 < float(np.mean(diff > 8)) < 0.05


def test_column_supersample_is_refused_for_colour_cameras():
    raw = minimal()
    raw["robots"][0]["stereo"] = {"column_supersample": 4}
    assert only(raw).startswith("robots[0].stereo.column_supersample: supersampling is for thermal and omni cameras")


def test_column_supersample_of_a_colour_camera_built_in_code_is_refused():
    import dataclasses

    import numpy as np

    from sim_fixtures.render import Light
    from sim_fixtures.scenario import STEREO_DEFAULT
    from sim_fixtures.sensors import make_cameras

    spec = dataclasses.replace(STEREO_DEFAULT, column_supersample=2)
    with pytest.raises(ValueError, match="column_supersample is for thermal and omni cameras"):
        make_cameras("stereo", spec, (8.0, 6.0), 2.7, Light(0.0, 0.5), np.random.default_rng(0))
