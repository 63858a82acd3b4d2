"""``target-tracker evaluate``: every metric per scenario, the same numbers whatever --jobs, JSON and a plot;
the free-corridor test and the goals on hand-made inputs."""

from __future__ import annotations

import json
import math

import pytest

from app.cli import main
from app.config import mission_config
from app.evaluate_command import (
    FREE_MARGIN_M,
    METRICS,
    braking_distance,
    contacts,
    corridor_free,
    evaluate,
    measure,
    print_table,
    summarise,
    summarise_family,
)
from sim_fixtures.scenario import scenario_from_dict
from sim_fixtures.scenario_families import FAMILIES, write

TICKS = 30  # 2 s of each scenario: every code path, a few seconds a run


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """One scenario of each family, run with --jobs 1."""
    root = tmp_path_factory.mktemp("families")
    files = [write(f, 1, 5, root / f)[0] for f in FAMILIES]
    return files, evaluate(files, jobs=1, max_ticks=TICKS, progress=False)


def _numbers(row: dict) -> dict:
    return {k: v for k, v in row.items() if k != "wall_s"}


def test_every_scenario_gets_every_metric(small) -> None:
    files, rows = small
    assert [r["scenario"] for r in rows] == [f.stem for f in files]
    assert [r["family"] for r in rows] == list(FAMILIES)
    for r in rows:
        assert "error" not in r, r.get("error")
        assert r["ticks"] == TICKS
        assert set(METRICS) <= set(r)
        assert 0.0 <= r["coverage"] <= 1.0 and r["collisions"] >= 0 and r["avoid_free_s"] >= 0
    crowd = rows[FAMILIES.index("crowd")]
    assert crowd["on_true_target"] is not None and crowd["on_true_target_n"] > 0


def test_jobs_2_gives_the_numbers_of_jobs_1_and_json_and_plot(small, tmp_path, capsys) -> None:
    files, rows = small
    png = tmp_path / "families.png"
    picked = [str(files[i]) for i in (0, 3, 4)]
    assert main(["evaluate", *picked, "--jobs", "2", "--json", "--plot", str(png), "--max-ticks", str(TICKS),
                 "--quiet"]) == 0
    result = json.loads(capsys.readouterr().out)
    got = [_numbers(r) for r in result["scenarios"]]
    want = [_numbers(r) for r in summarise([dict(rows[i]) for i in (0, 3, 4)])["scenarios"]]
    assert got == want
    assert list(result["families"]) == ["open", "crowd", "walking"]
    assert result["families"]["crowd"]["passed"]["on_target"] is not None
    assert result["families"]["open"]["passed"]["on_target"] is None
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_the_table_has_a_row_per_scenario_and_each_familys_goals(small, capsys) -> None:
    _, rows = small
    print_table(summarise([dict(r) for r in rows]))
    out = capsys.readouterr().out
    for r in rows:
        assert r["scenario"] in out
    for f in FAMILIES:
        assert f"\n{f}: 1 scenarios" in out
    assert out.count("median RMSE") == len(FAMILIES) and "on the true target" in out


def test_evaluate_refuses_a_bad_file_before_running(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\n')
    assert main(["evaluate", str(bad), "--quiet"]) == 2
    assert "missing required key" in capsys.readouterr().err


# -- the free corridor and the metrics on hand-made inputs


def _scenario(obstacles: list[dict] | None = None, bystanders: list[dict] | None = None):
    raw = {"name": "unit", "seed": 1, "duration_s": 10.0, "dt_s": 0.1, "world": {"size_m": [10.0, 10.0],
                                                                                "obstacles": obstacles or []},
           "target": {"kind": "human", "waypoints_m": [[8.0, 5.0]]},
           "robots": [{"name": "tracker", "start_pose": [5.0, 5.0, 0.0]}]}
    if bystanders:
        raw["bystanders"] = bystanders
    return scenario_from_dict(raw)


def test_the_corridor_is_the_swept_disc_over_the_braking_distance_plus_the_margin() -> None:
    cfg = mission_config({})
    length = braking_distance(cfg, 0.1)
    v = cfg.follow.max_speed_mps
    assert length == pytest.approx(v * 0.1 + v**2 / (2 * 1.5))
    reach = 0.19 + FREE_MARGIN_M  # from the centre line of the sweep
    pose = (5.0, 5.0, 0.0)

    def box_at(x: float, y: float) -> list[dict]:
        return [{"kind": "cylinder", "center_m": [x, y], "size_m": [0.1, 1.0]}]

    assert corridor_free(pose, length, 0.19, _scenario(), {}, {})
    ahead = 5.0 + length + reach + 0.1  # the cylinder's edge just inside the margin ahead
    assert not corridor_free(pose, length, 0.19, _scenario(box_at(ahead - 0.02, 5.0)), {}, {})
    assert corridor_free(pose, length, 0.19, _scenario(box_at(ahead + 0.02, 5.0)), {}, {})
    assert not corridor_free(pose, length, 0.19, _scenario(box_at(5.0, 5.0 + reach + 0.08)), {}, {})  # beside
    assert corridor_free(pose, length, 0.19, _scenario(box_at(5.0, 5.0 + reach + 0.12)), {}, {})
    assert corridor_free(pose, length, 0.19, _scenario(box_at(4.0, 5.0)), {}, {})  # behind, beyond the margin
    assert not corridor_free(pose, length, 0.19, _scenario(), {"target": (6.0, 5.0)}, {"target": 0.25})
    assert not corridor_free((9.5, 5.0, 0.0), length, 0.19, _scenario(), {}, {})  # facing a wall


def _line(t: float, mode: str, pose, est, gt, *, visible: bool = True, status: str = "tracking",
          others: dict | None = None) -> dict:
    return {"t": t, "mode": mode, "target_est": est, "target_gt": gt, "target_visible": visible,
            "target_status": status, "robot_pose_gt": pose, "others_gt": others or {}, "collisions": [],
            "avoid": "avoiding: stop" if mode == "avoiding" else ""}


def test_measure_counts_each_metric_from_truth() -> None:
    sc = _scenario(bystanders=[{"kind": "human", "name": "bystander0", "waypoints_m": [[2.0, 2.0]]}])
    cfg = mission_config({})
    far, near = {"bystander0": [2.0, 2.0]}, {"bystander0": [5.5, 5.0]}
    lines = [
        _line(0.0, "tracking", [5, 5, 0], [6.5, 5.0], [6.5, 5.0], others=far),  # in the standoff band
        _line(0.1, "avoiding", [5, 5, 0], [8.0, 5.0], [8.0, 5.0], others=far),  # nothing near: a free corridor
        _line(0.2, "avoiding", [5, 5, 0], [8.0, 5.0], [8.0, 5.0], others=near),  # a person ahead: justified
        _line(0.3, "searching", [5, 5, 0], None, [8.0, 5.0], status="lost", others=far),  # in view, untracked
        _line(0.4, "tracking", [5, 5, 0], [5.6, 5.0], [8.0, 5.0], others=near),  # on the bystander
    ]
    report = {"estimate_coverage": 0.8, "rmse_m": 0.1, "collisions": 0, "reacquisition_delays_s": [0.2, 0.5]}
    m = measure(sc, cfg, report, lines)
    assert m["avoiding_s"] == pytest.approx(0.2) and m["avoid_free_s"] == pytest.approx(0.1)
    assert m["avoid_free_stop_s"] == pytest.approx(0.1)
    assert m["standoff_share"] == pytest.approx(1 / 5)
    assert m["unseen_in_view_s"] == pytest.approx(0.1) and m["time_lost_s"] == pytest.approx(0.1)
    assert m["on_true_target"] == pytest.approx(3 / 4) and m["on_true_target_n"] == 4
    assert m["reacq_max_s"] == 0.5 and m["reacquisitions"] == 2
    assert m["avoid_free_starts"] == 1  # the spell began free; the person came after
    assert math.isclose(m["coverage"], 0.8)


def test_a_body_that_walks_into_a_standing_robot_is_told_from_the_robot_driving_into_one() -> None:
    def tick(t: float, robot_x: float, body_x: float, hit: bool) -> dict:
        return {**_line(t, "tracking", [robot_x, 5.0, 0.0], None, [9.0, 5.0], others={"bystander0": [body_x, 5.0]}),
                "collisions": ["bystander0"] if hit else []}

    walked = [tick(0.1 * k, 5.0, 6.0 - 0.1 * k, k == 6) for k in range(7)]  # the robot stands, the person comes
    driven = [tick(0.1 * k, 5.0 + 0.05 * k, 5.75, k == 6) for k in range(7)]  # the robot drives at a person
    wall = [{**tick(0.1 * k, 5.0, 9.0, False), "collisions": ["wall"] if k > 2 else []} for k in range(5)]
    assert contacts(walked) == (1, 1) and contacts(driven) == (1, 0) and contacts(wall) == (1, 0)


def _row(family: str, coverage: float, rmse: float, *, collisions: int = 0, free: float = 0.0,
         on: float | None = None) -> dict:
    return {"scenario": "x", "family": family, "coverage": coverage, "rmse_m": rmse, "collisions": collisions,
            "avoid_free_s": free, "on_true_target": on, "on_true_target_n": 0 if on is None else 100,
            "robot_collisions": collisions, "avoid_free_starts": 0,
            **{k: 0.0 for k in ("time_lost_s", "reacq_max_s", "avoid_free_stop_s", "standoff_share",
                                "unseen_in_view_s")}}


def test_family_goals() -> None:
    good = [_row("crowd", 0.95, 0.05, on=0.97) for _ in range(9)] + [_row("crowd", 0.5, 0.2, on=0.96)]
    s = summarise_family(good, "crowd")
    assert s["goals"]["coverage_share"] == pytest.approx(0.9) and s["pass"]
    assert s["dist"]["rmse_m"]["median"] == pytest.approx(0.05)
    two_low = good[:8] + [_row("crowd", 0.5, 0.2, on=0.96)] * 2
    assert not summarise_family(two_low, "crowd")["passed"]["coverage"]
    assert not summarise_family([*good[:9], _row("crowd", 0.95, 0.05, collisions=1, on=0.97)],
                                "crowd")["passed"]["collisions"]
    assert not summarise_family([*good[:9], _row("crowd", 0.95, 0.05, free=0.07, on=0.97)],
                                "crowd")["passed"]["avoid_free"]
    assert not summarise_family([_row("crowd", 0.95, 0.05, on=0.9)] * 3, "crowd")["passed"]["on_target"]
    assert not summarise_family([_row("open", 0.95, 0.09)] * 3, "open")["passed"]["rmse"]
    assert summarise_family([_row("open", 0.95, 0.05, on=0.5)] * 3, "open")["passed"]["on_target"] is None
