"""The mission tree end to end on the paper's scenarios, with the committed detector (Luo et al. section 4).

These are the long runs (marked ``slow``; ``make test`` runs them, ``make test-quick`` skips them). They
assert outcomes: estimate error (eq. 7), coverage, reacquisition, collisions, staying on the target.
``square`` runs its first lap and a half here (450 of 900 ticks); ``make scenarios`` runs every scenario
whole and prints the figures the README quotes.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from app.config import mission_config
from app.mission import run_mission
from perception.mapping.grid import FREE, OCCUPIED
from perception.mapping.metrics import map_accuracy
from sim_fixtures.scenario import load_scenario
from sim_fixtures.truth_map import rasterise_truth

pytestmark = pytest.mark.slow
ROOT = Path(__file__).parents[1]


def _run(name: str, tmp_path: Path, max_ticks: int | None = None) -> tuple[dict, list[dict]]:
    sc = load_scenario(name)
    cfg = mission_config(sc.mission)
    trace = tmp_path / f"{name}.jsonl"
    out = run_mission(sc, cfg, max_ticks=max_ticks, trace=trace, report=tmp_path / f"{name}.json")
    return out, [json.loads(line) for line in trace.read_text().splitlines()]


SQUARE_TICKS = 450  # the target's whole 2 m square and half of the next lap (README: all 900 ticks)


def test_square_matches_the_paper(tmp_path) -> None:
    out, lines = _run("square", tmp_path, max_ticks=SQUARE_TICKS)
    assert out["ticks"] == SQUARE_TICKS
    assert out["rmse_m"] <= 0.10, out["rmse_m"]  # the paper: about 0.1 m
    assert out["estimate_coverage"] >= 0.95
    assert out["collisions"] == 0
    assert all(ln["mode"] in ("tracking", "reacquiring", "detecting") for ln in lines)


def test_hide_and_seek_goes_to_last_known_searches_and_reacquires(hide_and_seek_run) -> None:
    out, lines = hide_and_seek_run.report, hide_and_seek_run.lines
    modes = {ln["mode"] for ln in lines}
    assert "going_to_last_known" in modes
    assert out["reacquisitions"] >= 1
    assert out["reacquisition_delays_s"] and max(out["reacquisition_delays_s"]) <= 5.0, out["reacquisition_delays_s"]
    assert out["collisions"] == 0
    # the robot ends with the target: it was found again after hiding
    assert lines[-1]["target_box"] is not None


def test_bystander_never_steals_the_estimate(tmp_path) -> None:
    out, lines = _run("bystander", tmp_path)
    assert out["on_target_share"] >= 0.95, out["on_target_share"]
    assert out["estimate_coverage"] >= 0.8
    assert out["collisions"] == 0
    crossing = [ln for ln in lines if ln["target_est"] and abs(ln["others_gt"]["passer_by"][1] - 3.5) < 1.0]
    assert crossing, "the bystander crossed the line of sight during the run"
    assert all(math.dist(ln["target_est"], ln["target_gt"]) < 0.6 for ln in crossing)


def test_hide_and_seek_map_matches_the_world_and_holds_the_last_known_position(hide_and_seek_run):
    scenario = hide_and_seek_run.scenario  # the same run as the outcome test above
    keep = hide_and_seek_run
    ctx = keep.runs["tracker"].ctx
    grid = ctx.world_map
    classes = grid.classes()
    truth = rasterise_truth(scenario, grid.config, scan_height_m=None)
    acc = map_accuracy(classes, truth.surface, truth.free, truth.dont_care)
    assert (classes == OCCUPIED).sum() > 100 and (classes == FREE).sum() > 1000
    # measured after the whole run: 0.938 and 0.955 (the depth camera's map covers what it looked at: about a
    # third of the room); 0.878 and 0.946 since the robot keeps pace with the target (issue 21: it follows the
    # target for 93 % of the run instead of 60 %, searching no more, and sees the far walls from farther, where
    # 4 m stereo depth places their cells 2-3 cells off)
    assert acc.occupied_precision_1cell > 0.85  # what the depth camera calls an obstacle is one
    assert acc.free_accuracy > 0.93
    keyed = [o for o in ctx.map_objects.objects if o.label == "target_last_known"]
    assert len(keyed) == 1 and math.isfinite(keyed[0].x)
