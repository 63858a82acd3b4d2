"""perception.avoidance.AvoidEscalation alone: stop -> back_off -> other_side -> clear, each stage held for its time
on the clock it is stepped with, and the command each stage gives.

Times are binary fractions (0.5, 1.25, ...) so that "exactly at the boundary" is exact in floating point.
"""

from __future__ import annotations

import pytest
from hypothesis import example, given
from hypothesis import strategies as st

from perception.avoidance import BACK_OFF, CLEAR, ESCALATION, OTHER_SIDE, STEER, STOP, AvoidEscalation

STOP_S, BACK_OFF_S, SPEED, TURN = 0.5, 1.25, 0.125, 0.75
T0 = 10.0


def escalation(**kw) -> AvoidEscalation:
    return AvoidEscalation(**{"stop_s": STOP_S, "back_off_s": BACK_OFF_S, "back_off_speed_mps": SPEED,
                              "turn_rate_rps": TURN, **kw})


def test_the_stages_come_in_order_each_held_for_its_time_and_change_exactly_at_the_boundary() -> None:
    e = escalation()
    assert e.stage == CLEAR and not e.active
    e.start(T0, side=1.0)
    assert e.stage == STOP and e.active and e.since == T0
    # (clock, stage after the step, command)
    timeline = [
        (T0, STOP, (0.0, 0.0, 0.0)),
        (T0 + 0.25, STOP, (0.0, 0.0, 0.0)),
        (T0 + STOP_S - 1e-9, STOP, (0.0, 0.0, 0.0)),
        (T0 + STOP_S, BACK_OFF, (-SPEED, 0.0, 0.0)),  # exactly at the boundary: the next stage
        (T0 + STOP_S + 1.0, BACK_OFF, (-SPEED, 0.0, 0.0)),
        (T0 + STOP_S + BACK_OFF_S - 1e-9, BACK_OFF, (-SPEED, 0.0, 0.0)),
        (T0 + STOP_S + BACK_OFF_S, OTHER_SIDE, (0.0, 0.0, TURN)),
        (T0 + STOP_S + 2 * BACK_OFF_S - 1e-9, OTHER_SIDE, (0.0, 0.0, TURN)),
    ]
    for now, stage, cmd in timeline:
        assert e.step(now) == cmd, now
        assert e.stage == stage and e.active, now
    assert e.since == T0 + STOP_S + BACK_OFF_S  # the turn began when the back-off's time was up
    assert e.step(T0 + STOP_S + 2 * BACK_OFF_S) is None  # over: the caller's command passes
    assert e.stage == CLEAR and not e.active
    assert e.step(T0 + 100.0) is None and e.stage == CLEAR  # stays clear until started again


@pytest.mark.parametrize(("side", "expected"), [(1.0, 1.0), (0.2, 1.0), (0.0, 1.0), (-1.0, -1.0), (-0.01, -1.0)])
def test_other_side_turns_on_the_spot_toward_the_side_given_at_start(side: float, expected: float) -> None:
    e = escalation()
    e.start(T0, side)
    assert e.side == expected
    e.step(T0 + STOP_S)
    assert e.step(T0 + STOP_S + BACK_OFF_S) == (0.0, 0.0, TURN * expected)
    assert e.command() == (0.0, 0.0, TURN * expected)


def test_the_commands_of_each_stage_with_the_defaults() -> None:
    e = AvoidEscalation()
    assert (e.stop_s, e.back_off_s, e.back_off_speed_mps, e.turn_rate_rps) == (0.6, 1.2, 0.15, 0.9)
    e.start(0.0, -1.0)
    assert e.step(0.0) == (0.0, 0.0, 0.0)  # stand still
    assert e.step(0.6) == (-0.15, 0.0, 0.0) and e.stage == BACK_OFF  # straight back at back_off_speed_mps
    assert e.step(1.8) == (0.0, 0.0, -0.9) and e.stage == OTHER_SIDE  # right, the side given
    assert e.step(3.0) is None and e.stage == CLEAR


def test_active_only_in_the_escalation_stages() -> None:
    e = escalation()
    for stage in (CLEAR, STEER):
        e.stage = stage
        assert not e.active
        assert e.step(T0) is None and e.stage == stage  # nothing to advance
    for stage in ESCALATION:
        e.stage = stage
        assert e.active
    assert ESCALATION == (STOP, BACK_OFF, OTHER_SIDE)


def test_start_while_escalating_restarts_from_stop_with_the_new_side() -> None:
    e = escalation()
    e.start(T0, 1.0)
    e.step(T0 + STOP_S)
    e.step(T0 + STOP_S + BACK_OFF_S)
    assert e.stage == OTHER_SIDE
    e.start(T0 + 2.0, -1.0)
    assert (e.stage, e.since, e.side) == (STOP, T0 + 2.0, -1.0)
    assert e.step(T0 + 2.0 + STOP_S - 1e-9) == (0.0, 0.0, 0.0)  # the stop is held again in full
    assert e.step(T0 + 2.0 + STOP_S) == (-SPEED, 0.0, 0.0)


def test_start_after_clear_runs_the_whole_escalation_again() -> None:
    e = escalation()
    e.start(T0, 1.0)
    for dt in (STOP_S, STOP_S + BACK_OFF_S, STOP_S + 2 * BACK_OFF_S):
        e.step(T0 + dt)
    assert e.stage == CLEAR
    t1 = T0 + 20.0
    e.start(t1, 1.0)
    stages = []
    for dt in (0.0, STOP_S, STOP_S + BACK_OFF_S, STOP_S + 2 * BACK_OFF_S):
        e.step(t1 + dt)
        stages.append(e.stage)
    assert stages == [STOP, BACK_OFF, OTHER_SIDE, CLEAR]


# ---------------------------------------------------------------------------------------------- properties
ORDER = {**{s: i for i, s in enumerate(ESCALATION)}, CLEAR: len(ESCALATION)}
TOTAL = STOP_S + 2 * BACK_OFF_S
gaps = st.lists(st.floats(min_value=1e-3, max_value=2.0, allow_nan=False), min_size=1, max_size=40)


def _run(start: float, steps: list[float]) -> list[tuple[float, str]]:
    e = escalation()
    e.start(start, 1.0)
    times, t = [], start
    for g in steps:
        t += g
        times.append(t)
    out = []
    for now in times:
        cmd = e.step(now)
        assert (cmd is None) == (e.stage == CLEAR)
        out.append((now, e.stage))
    return out


@given(start=st.floats(min_value=-100.0, max_value=100.0, allow_nan=False), steps=gaps)
def test_property_monotone_and_never_ahead_of_its_times(start: float, steps: list[float]) -> None:
    """The stages only go forward, and none is reached before the stages ahead of it have had their times."""
    seen = _run(start, steps)
    ranks = [ORDER[s] for _, s in seen]
    assert ranks == sorted(ranks)
    earliest = {STOP: 0.0, BACK_OFF: STOP_S, OTHER_SIDE: STOP_S + BACK_OFF_S, CLEAR: TOTAL}
    for now, stage in seen:
        assert now - start >= earliest[stage], (now - start, stage)


@example(start=0.0, steps=[0.75, 2.25])  # back_off from 0.75; at 3.0 (= TOTAL) it only reaches other_side
@given(start=st.floats(min_value=-100.0, max_value=100.0, allow_nan=False), steps=gaps)
def test_property_monotone_and_clear_once_its_total_time_has_passed(start: float, steps: list[float]) -> None:
    seen = _run(start, steps)
    ranks = [ORDER[s] for _, s in seen]
    assert ranks == sorted(ranks)
    for now, stage in seen:
        if now - start >= TOTAL:
            assert stage == CLEAR, (now - start, stage)


def test_relieve_ends_a_stop_on_a_clear_stop_distance_and_the_rest_on_a_clear_slowing_distance() -> None:
    for stage_time, stage in ((T0, STOP), (T0 + STOP_S, BACK_OFF), (T0 + STOP_S + BACK_OFF_S, OTHER_SIDE)):
        e = escalation()
        e.start(T0, 1.0)
        e.step(stage_time)
        assert e.stage == stage
        e.relieve(stop_clear=False, slow_clear=False)
        assert e.stage == stage, "blocked: it goes on"
        e.relieve(stop_clear=True, slow_clear=False)
        assert e.stage == (CLEAR if stage == STOP else stage), "clear of the stop only: a stop ends, a back-off not"
        e.relieve(stop_clear=True, slow_clear=True)
        assert e.stage == CLEAR and e.step(stage_time + 0.01) is None


@given(st.floats(0.0, 2.0), st.floats(0.0, 2.0))
def test_the_stopping_distance_grows_with_speed_and_covers_the_braking(v1: float, v2: float) -> None:
    from perception.avoidance import stopping_distance

    lo, hi = sorted((v1, v2))
    assert stopping_distance(lo, 0.25, 1.0, 0.2) <= stopping_distance(hi, 0.25, 1.0, 0.2)
    # braking from v at a over v^2 / (2 a), after v * reaction: the kinematics, by integration
    dt, v, x = 1e-4, hi, hi * 0.25
    while v > 0:
        x += v * dt
        v -= 1.0 * dt
    assert abs(stopping_distance(hi, 0.25, 1.0, 0.2) - 0.2 - x) < 1e-3
    assert stopping_distance(-1.0, 0.25, 1.0, 0.2) == 0.2  # reversing: the margin only
