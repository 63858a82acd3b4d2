"""Generated scenario families (issue 21): valid, deterministic, feasible, and each family what it says."""

from __future__ import annotations

import math
import tomllib

import numpy as np
import pytest

from app.cli import main
from app.config import FollowConfig
from sim_fixtures.scenario import scenario_from_dict
from sim_fixtures.scenario_families import (
    FAMILIES,
    PATH_CLEARANCE_M,
    ROBOT_MAX_SPEED_MPS,
    START_RANGE_M,
    WALL_MARGIN_M,
    family_of,
    footprint_distance,
    generate,
    path_points,
    segment_points,
    to_toml,
    write,
)
from sim_fixtures.validate import problems

SEEDS = (0, 1, 7, 2027)
N = 6


@pytest.fixture(scope="module")
def drawn() -> dict[str, list[dict]]:
    return {f: [raw for s in SEEDS for raw in generate(f, N, s)] for f in FAMILIES}


def _actors(raw: dict) -> list[dict]:
    return [raw["target"], *raw.get("bystanders", [])]


@pytest.mark.parametrize("family", FAMILIES)
def test_every_scenario_validates_and_round_trips_through_toml(drawn, family) -> None:
    for raw in drawn[family]:
        assert problems(raw) == [], raw["name"]
        text = to_toml(raw)
        assert text.startswith(f"# family: {family}.")
        assert tomllib.loads(text) == raw
        scenario_from_dict(tomllib.loads(text), raw["name"])


def test_names_record_the_family() -> None:
    raw = generate("crowd", 4, 7)[3]
    assert raw["name"] == "crowd_s7_03" and "family crowd" in raw["description"]
    assert family_of("crowd_s7_03") == "crowd" and family_of("open_s2027_11") == "open"
    assert family_of("square") is None and family_of("crowd_s7") is None and family_of("party_s1_02") is None


@pytest.mark.parametrize("family", FAMILIES)
def test_same_seed_same_scenarios_and_scenario_k_independent_of_n(family) -> None:
    assert generate(family, 3, 5) == generate(family, 3, 5)
    assert generate(family, 6, 5)[:3] == generate(family, 3, 5)
    assert generate(family, 2, 5) != generate(family, 2, 6)


def test_written_files_are_the_same_bytes_every_time(tmp_path) -> None:
    a, b = write("occluded", 3, 11, tmp_path / "a"), write("occluded", 3, 11, tmp_path / "b")
    assert [p.name for p in a] == ["occluded_s11_00.toml", "occluded_s11_01.toml", "occluded_s11_02.toml"]
    assert [p.read_bytes() for p in a] == [p.read_bytes() for p in b]


@pytest.mark.parametrize("family", FAMILIES)
def test_paths_are_feasible_and_the_robot_starts_clear_facing_the_target(drawn, family) -> None:
    for raw in drawn[family]:
        sx, sy = raw["world"]["size_m"]
        obstacles = raw["world"]["obstacles"]
        for actor in _actors(raw):
            pts = path_points(actor["waypoints_m"], actor["loop"])
            margin = WALL_MARGIN_M if actor is raw["target"] else 0.6
            assert np.all((pts >= margin - 1e-9) & (pts <= np.array([sx, sy]) - margin + 1e-9)), raw["name"]
            for ob in obstacles:
                assert np.min(footprint_distance(pts, ob)) >= PATH_CLEARANCE_M - 1e-9, (raw["name"], ob)
        x, y, th = raw["robots"][0]["start_pose"]
        target = raw["target"]["waypoints_m"][0]
        assert START_RANGE_M[0] - 0.01 <= math.dist((x, y), target) <= START_RANGE_M[1] + 0.01
        bearing = math.atan2(target[1] - y, target[0] - x)
        assert abs((th - bearing + math.pi) % (2 * math.pi) - math.pi) <= 0.11
        sight = segment_points((x, y), target)
        for ob in obstacles:
            assert footprint_distance(np.array([[x, y]]), ob)[0] >= 0.19 + 0.5
            assert np.min(footprint_distance(sight, ob)) >= 0.3  # the target is in view at the start
        for actor in _actors(raw):  # nothing walks into the robot where it stands
            assert np.min(np.hypot(*(path_points(actor["waypoints_m"], actor["loop"]) - [x, y]).T)) >= 0.99


def test_the_speed_limit_is_the_missions(drawn) -> None:
    assert FollowConfig().max_speed_mps >= max(1.3, ROBOT_MAX_SPEED_MPS), "the follower keeps up with every family"
    for family in FAMILIES:
        speeds = [raw["target"]["speed_mps"] for raw in drawn[family]]
        if family == "walking":
            assert all(0.8 <= v <= 1.3 for v in speeds)
            assert all(raw["target"]["kind"] == "human" for raw in drawn[family])
        else:
            assert all(0.15 <= v <= ROBOT_MAX_SPEED_MPS for v in speeds)
            assert {raw["target"]["kind"] for raw in drawn[family]} == {"human", "robot"}


def test_families_vary_what_the_issue_asks(drawn) -> None:
    every = [raw for f in FAMILIES for raw in drawn[f]]
    assert len({tuple(r["world"]["size_m"]) for r in every}) == len(every)
    assert {r["world"]["floor_texture"] for r in every} >= {"tiles", "wood", "concrete", "carpet"}
    assert len({r["world"]["lighting"]["brightness"] for r in every}) > 50
    assert any(r["target"]["start_delay_s"] > 0 for r in every) and any(r["target"]["pause_s"] > 0 for r in every)
    assert {r["target"]["loop"] for r in every} == {True, False}
    assert any(len(r["target"]["waypoints_m"]) >= 4 for r in every)  # turns
    kinds = {o["kind"] for r in every for o in r["world"]["obstacles"]}
    assert kinds == {"box", "cylinder"}

    def near(raw: dict) -> int:
        pts = path_points(raw["target"]["waypoints_m"], raw["target"]["loop"])
        return sum(np.min(footprint_distance(pts, o)) <= 0.5 for o in raw["world"]["obstacles"])

    assert np.mean([near(r) >= 2 for r in drawn["cluttered"]]) > 0.8
    occluders = [sum(o.get("name", "").startswith("occluder") for o in r["world"]["obstacles"])
                 for r in drawn["occluded"]]
    assert min(occluders) >= 1
    crowd = drawn["crowd"]
    assert all(b["kind"] == r["target"]["kind"] for r in crowd for b in r.get("bystanders", []))
    assert np.mean([len(r.get("bystanders", [])) >= 2 for r in crowd]) > 0.8
    for f in FAMILIES:
        if f != "crowd":
            assert all(b["kind"] != r["target"]["kind"] for r in drawn[f] for b in r.get("bystanders", []))


def test_cli_generate_writes_files_that_validate(tmp_path, capsys) -> None:
    out = tmp_path / "walking"
    assert main(["scenario", "generate", "--family", "walking", "--n", "3", "--seed", "4", "--out", str(out)]) == 0
    files = sorted(out.glob("*.toml"))
    assert [f.stem for f in files] == ["walking_s4_00", "walking_s4_01", "walking_s4_02"]
    assert main(["scenario", "validate", *map(str, files)]) == 0
    assert capsys.readouterr().out.count(": ok") == 3
