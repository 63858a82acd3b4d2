"""The mission tree end to end on the paper's scenarios, with the committed detector (Luo et al. section 4).

These are the long runs (marked ``slow``; CI runs them all, ``make test-quick`` skips them). They
assert outcomes: estimate error (eq. 7), coverage, reacquisition, collisions, staying on the target.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from app.config import mission_config
from app.mission import run_mission
from sim_fixtures.scenario import load_scenario

pytestmark = pytest.mark.slow
ROOT = Path(__file__).parents[1]


def _run(name: str, tmp_path: Path, max_ticks: int | None = None) -> tuple[dict, list[dict]]:
    sc = load_scenario(name)
    cfg = mission_config(sc.mission)
    trace = tmp_path / f"{name}.jsonl"
    out = run_mission(sc, cfg, max_ticks=max_ticks, trace=trace, report=tmp_path / f"{name}.json")
    return out, [json.loads(line) for line in trace.read_text().splitlines()]


def test_square_matches_the_paper(tmp_path) -> None:
    out, lines = _run("square", tmp_path)
    assert out["rmse_m"] <= 0.10, out["rmse_m"]  # the paper: about 0.1 m
    assert out["estimate_coverage"] >= 0.95
    assert out["collisions"] == 0
    assert all(ln["mode"] in ("tracking", "reacquiring", "detecting") for ln in lines)


def test_hide_and_seek_goes_to_last_known_searches_and_reacquires(tmp_path) -> None:
    out, lines = _run("hide_and_seek", tmp_path)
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
