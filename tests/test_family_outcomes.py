"""A small version of ``make evaluate`` (issue 21): the first scenario of each generated family, seed 2026, run
for 20 s through ``evaluate``, with the outcomes the mission meets on all of them asserted, so that the suite
fails when one of them breaks. The whole families (40 scenarios each) are ``make evaluate``'s, in the README."""

from __future__ import annotations

import pytest

from app.evaluate_command import evaluate
from sim_fixtures.scenario_families import FAMILIES, write

SEED, TICKS = 2026, 300


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    root = tmp_path_factory.mktemp("family_outcomes")
    files = [write(f, 1, SEED, root / f)[0] for f in FAMILIES]
    return {r["family"]: r for r in evaluate(files, jobs=1, max_ticks=TICKS, progress=False)}


@pytest.mark.parametrize("family", FAMILIES)
def test_no_avoidance_with_a_free_corridor_and_no_collision_of_its_own(rows, family) -> None:
    row = rows[family]
    assert "error" not in row, row.get("error")
    assert row["avoid_free_s"] == 0.0, f"{family}: avoiding {row['avoid_free_s']} s with the corridor free"
    assert row["robot_collisions"] == 0, f"{family}: drove into {row['collided_with']}"


@pytest.mark.parametrize("family", FAMILIES)
def test_the_target_is_kept(rows, family) -> None:
    row = rows[family]
    assert row["coverage"] >= COVERAGE[family], (family, row["coverage"])
    assert row["rmse_m"] is not None and row["rmse_m"] <= RMSE[family], (family, row["rmse_m"])
    if row["on_true_target"] is not None:
        assert row["on_true_target"] >= 0.95


# measured on these five runs (2026-12-22): coverage 1.0, 1.0, 1.0, 1.0 and 0.26; RMSE 0.073, 0.021, 0.021, 0.142 and
# 0.214 m. The floors leave room for other machines' float noise and fail when an outcome breaks. walking misses
# issue 21's goals (README, "Generated scenario families"): its floor only catches it getting worse.
COVERAGE = {"open": 0.9, "cluttered": 0.9, "occluded": 0.9, "crowd": 0.9, "walking": 0.2}
RMSE = {"open": 0.1, "cluttered": 0.06, "occluded": 0.06, "crowd": 0.2, "walking": 0.3}
