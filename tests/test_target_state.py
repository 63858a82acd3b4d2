"""perception.target_state (waiting, coasting, lost by the time unseen) and the ``[mission.target]`` config that
sets its horizons, with the keys that moved there refused by name."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from app.config import ConfigError, MissionConfig, mission_config
from perception.target_state import (
    COASTING,
    LOST,
    STATES,
    UNSEEN_STATES,
    WAITING,
    TargetStateConfig,
    estimate_is_fresh,
    expected_position,
    unseen_state,
)

CFG = TargetStateConfig(coast_s=0.5, forget_s=2.0)  # binary fractions: "at coast_s" is exact


def test_defaults_and_states() -> None:
    d = TargetStateConfig()
    assert (d.coast_s, d.forget_s) == (0.6, 3.0)
    assert MissionConfig().target == d
    assert STATES == ("waiting", "tracking", "reacquiring", "coasting", "lost")
    assert UNSEEN_STATES == (COASTING, LOST)


@pytest.mark.parametrize(("unseen_s", "state"), [
    (0.0, COASTING), (0.25, COASTING), (0.5 - 1e-9, COASTING), (0.5, COASTING),  # at coast_s: still coasting
    (0.5 + 1e-9, LOST), (1.0, LOST), (2.0, LOST), (1e6, LOST)])
def test_unseen_state_coasts_up_to_coast_s_then_is_lost(unseen_s: float, state: str) -> None:
    assert unseen_state(True, unseen_s, CFG) == state


@pytest.mark.parametrize("unseen_s", [0.0, 0.5, 5.0, math.inf, math.nan])
def test_waiting_before_the_first_sighting_whatever_the_time(unseen_s: float) -> None:
    assert unseen_state(False, unseen_s, CFG) == WAITING


@pytest.mark.parametrize("unseen_s", [math.inf, math.nan])
def test_unseen_for_an_unknown_or_infinite_time_is_lost(unseen_s: float) -> None:
    # a target seen once whose last sighting time is missing (now - (-inf)) or broken (NaN) is not coasting
    assert unseen_state(True, unseen_s, CFG) == LOST


@pytest.mark.parametrize(("since_s", "fresh"), [
    (0.0, True), (0.25, True), (0.5, True), (0.5 + 1e-9, False), (1.0, False),
    (math.inf, False), (-math.inf, False), (math.nan, False)])
def test_estimate_is_fresh_up_to_coast_s_and_never_for_non_finite_ages(since_s: float, fresh: bool) -> None:
    assert estimate_is_fresh(since_s, CFG) is fresh


def test_fresh_estimate_and_coasting_agree_on_the_same_horizon() -> None:
    for k in range(0, 41):
        t = k * 0.03125
        assert estimate_is_fresh(t, CFG) == (unseen_state(True, t, CFG) == COASTING), t


# ------------------------------------------------------------------------------------------------ config
def problems(raw: dict) -> list[str]:
    with pytest.raises(ConfigError) as exc:
        mission_config(raw)
    return exc.value.problems


def test_target_section_sets_the_horizons() -> None:
    cfg = mission_config({"target": {"coast_s": 1.5, "forget_s": 4.0}})
    assert cfg.target == TargetStateConfig(coast_s=1.5, forget_s=4.0)
    assert mission_config({"target": {"coast_s": 3.0}}).target.coast_s == 3.0  # equal to forget_s: allowed


@pytest.mark.parametrize("target", [{"coast_s": 0.0}, {"coast_s": 3.5}, {"coast_s": 2.0, "forget_s": 1.0}])
def test_coast_s_must_be_positive_and_at_most_forget_s(target: dict) -> None:
    found = problems({"target": target})
    assert len(found) == 1 and found[0].startswith("target.coast_s (") and "target.forget_s" in found[0], found


@pytest.mark.parametrize("key,value", [("coast_s", math.nan), ("coast_s", math.inf), ("forget_s", math.nan)])
def test_a_non_finite_horizon_is_refused_by_name(key: str, value: float) -> None:
    assert problems({"target": {key: value}}) == [f"target.{key}: must be a finite number (got {value})"]


def test_a_negative_coast_s_is_refused_by_name() -> None:
    assert problems({"target": {"coast_s": -0.1}}) == ["target.coast_s: must not be negative (got -0.1)"]


def test_unknown_key_in_target_gets_a_suggestion() -> None:
    found = problems({"target": {"coast": 1.0}})
    assert found == ["target.coast: unknown key (did you mean 'coast_s'?)"]


@pytest.mark.parametrize(("raw", "where"), [
    ({"tracking": {"lost_after": 1.0}}, "tracking.lost_after"),
    ({"recovery": {"coast_s": 1.0}}, "recovery.coast_s"),
])
def test_moved_keys_say_where_they_went(raw: dict, where: str) -> None:
    found = problems(raw)
    assert len(found) == 1 and found[0].startswith(f"{where}: moved to target.coast_s"), found


def test_moved_keys_inside_a_robots_table_are_refused_with_the_robots_path() -> None:
    found = problems({"robots": {"r1": {"tracking": {"lost_after": 1.0}}, "r2": {"recovery": {"coast_s": 0.4}}}})
    assert sorted(found) == sorted([
        "robots.r1.tracking.lost_after: moved to target.coast_s (the target is lost once unseen for longer)",
        "robots.r2.recovery.coast_s: moved to target.coast_s"]), found


def test_a_robots_table_is_checked_across_keys_too() -> None:
    found = problems({"robots": {"r1": {"target": {"coast_s": 5.0}}}})
    assert len(found) == 1 and found[0].startswith("robots.r1.target.coast_s (5.0)"), found
    ok = mission_config({"robots": {"r1": {"target": {"coast_s": 1.0}}}})
    assert ok.for_robot("r1").target.coast_s == 1.0 and ok.for_robot("r2").target.coast_s == 0.6


@pytest.mark.parametrize("attempts", [0, -1])
def test_recovery_needs_at_least_one_attempt(attempts: int) -> None:
    found = problems({"recovery": {"attempts": attempts}})
    assert len(found) == 1 and found[0].startswith("recovery.attempts: must"), found


def test_recovery_attempts_must_be_an_integer() -> None:
    found = problems({"recovery": {"attempts": 1.5}})
    assert len(found) == 1 and found[0].startswith("recovery.attempts: expected"), found
    assert mission_config({"recovery": {"attempts": 3}}).recovery.attempts == 3


# ------------------------------------------------------------------------------------------------ expected_position
SURE = ((0.5, -0.25), 1e-4 * np.eye(2))  # walking at 0.56 m/s, known to 1 cm/s


def test_a_walking_target_is_carried_on_at_its_velocity_up_to_the_horizon() -> None:
    last = (2.0, 1.0)
    assert expected_position(last, 10.0, SURE, 10.0, 3.0) == pytest.approx(last)
    assert expected_position(last, 10.0, SURE, 12.0, 3.0) == pytest.approx((3.0, 0.5))
    assert expected_position(last, 10.0, SURE, 20.0, 3.0) == pytest.approx((3.5, 0.25))  # 3 s at most
    assert expected_position(last, 10.0, SURE, 9.0, 3.0) == pytest.approx(last)  # a clock behind: no step back


@pytest.mark.parametrize("velocity", [
    None,
    ((0.05, 0.0), 1e-6 * np.eye(2)),  # slower than moving_mps: standing
    ((0.3, 0.0), 0.04 * np.eye(2)),  # 0.3 m/s, +-0.2 m/s: not told from standing (within two sigma)
    ((math.nan, 0.0), 1e-4 * np.eye(2)),
    ((0.5, 0.0), np.diag([math.inf, math.inf])),
])
def test_a_standing_or_unsure_target_stays_where_it_was(velocity) -> None:
    assert expected_position((2.0, 1.0), 0.0, velocity, 2.0, 3.0) == pytest.approx((2.0, 1.0))


def test_a_zero_horizon_is_the_last_known_position() -> None:
    assert expected_position((2.0, 1.0), 0.0, SURE, 2.0, 0.0) == pytest.approx((2.0, 1.0))


@given(st.floats(-5, 5), st.floats(-5, 5), st.floats(0, 20), st.floats(0.1, 10))
def test_the_carried_distance_is_the_speed_times_the_time_capped_at_the_horizon(vx, vy, dt, horizon) -> None:
    speed = math.hypot(vx, vy)
    got = expected_position((0.0, 0.0), 0.0, ((vx, vy), 1e-6 * np.eye(2)), dt, horizon)
    moved = float(np.hypot(*got))
    if speed < 0.1:
        assert moved == 0.0
    else:
        assert moved == pytest.approx(speed * min(dt, horizon), rel=1e-9, abs=1e-12)
        if moved > 1e-9:  # along the velocity
            assert float(np.dot(got, (vx, vy))) == pytest.approx(moved * speed, rel=1e-9)
