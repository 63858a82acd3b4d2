"""Stance trials of the TMF experiment (experiments.tmf.trials): the simulator's turn at a pause, the trial draw, the
summary over trials, and two short stances (1 s pauses) with the claims that `make experiment-tmf` makes over eight
(experiments.tmf.checks stances)."""

from __future__ import annotations

import dataclasses
import math

import pytest

from experiments.tmf import checks, trials
from experiments.tmf.experiment import TmfSettings
from sim_fixtures.scenario import load_scenario
from sim_fixtures.world import ScriptedPath


def test_turn_applies_only_while_paused_at_its_waypoint():
    path = ScriptedPath([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)], 0.5, False, pause_s=2.0, start_delay_s=1.0,
                        pause_turn_deg=(30.0, -45.0))
    x, y, h, v, _ = path.state(0.5)  # before the start delay ends: at waypoint 0, turned by 30 degrees
    assert (x, y, v) == (0.0, 0.0, 0.0) and math.degrees(h) == pytest.approx(30.0)
    _, _, h, v, _ = path.state(1.0 + 1.0)  # walking the first leg: the walking direction
    assert v == 0.5 and h == pytest.approx(0.0)
    x, y, h, v, _ = path.state(1.0 + 2.0 + 1.0)  # paused at waypoint 1: turned by -45 degrees
    assert (x, y, v) == (1.0, 0.0, 0.0) and math.degrees(h) == pytest.approx(-45.0)
    _, _, h, v, _ = path.state(1.0 + 4.0 + 1.0)  # second leg: walking north
    assert v == 0.5 and math.degrees(h) == pytest.approx(90.0)
    _, _, h, v, _ = path.state(100.0)  # at the last waypoint, no turn given: the walking direction
    assert v == 0.0 and math.degrees(h) == pytest.approx(90.0)


def test_no_turns_leave_the_path_unchanged():
    pts = [(0.0, 0.0), (2.0, 1.0), (3.0, 3.0)]
    a, b = ScriptedPath(pts, 0.4, True, 1.0), ScriptedPath(pts, 0.4, True, 1.0, pause_turn_deg=())
    for t in (0.0, 1.3, 5.6, 7.0, 12.9, 30.1):
        assert a.state(t) == b.state(t)


def test_there_and_back_turns_at_both_ends():
    path = ScriptedPath([(0.0, 0.0), (1.0, 0.0)], 1.0, True, pause_s=1.0, pause_turn_deg=(10.0, 20.0))
    assert math.degrees(path.state(1.5)[2]) == pytest.approx(20.0)  # paused at waypoint 1, facing +x, turned 20
    assert math.degrees(path.state(3.5)[2]) == pytest.approx(-170.0)  # back at waypoint 0, facing -x, turned 10


def test_trial_scenarios_are_deterministic_and_distinct():
    base = load_scenario("tmf_two_robots")
    a, b, c = (trials.trial_scenario(base, k) for k in (0, 0, 1))
    assert a == b and a != c
    assert a.seed == base.seed + 1 and c.seed == base.seed + 2
    turns = a.target.pause_turn_deg
    assert len(turns) == len(base.target.waypoints_m)
    assert all(abs(t) <= 2 * trials.DEFAULT_STANCE_SD_DEG for t in turns) and any(t != 0.0 for t in turns)
    still = trials.trial_scenario(base, 3, stance_sd_deg=0.0)
    assert set(still.target.pause_turn_deg) == {0.0}
    assert dataclasses.replace(still, seed=base.seed, target=base.target) == base


def _fake(k: int, s: float, o: float, a: float, m: float, occ=(30.0, 8.0, 6.0, 12.0)) -> dict:
    rng = {"n": 10, "stereo_features_mm": 4.0 * s, "stereo_mm": s, "od_fusion_mm": o, "average_mm": a, "map_mm": m}
    empty = {"n": 0, **{f"{name}_mm": None for name in ("stereo_features", "stereo", "od_fusion", "average", "map")}}
    return {
        "trial": k, "seed": 32 + k, "pause_turn_deg": [0.0],
        "ranges": {"close": dict(rng), "medium": dict(rng), "long": empty},
        "occlusion": {"n": 5, "stereo_features_mm": occ[0] + 1.0, "stereo_mm": occ[0], "od_fusion_mm": occ[1],
                      "weighted_mm": occ[2], "weighted_eq6_mm": occ[3]},
    }


def test_summary_means_intervals_wins_and_goals():
    out = trials.summarise_trials([_fake(0, 4.0, 2.0, 3.0, 1.0), _fake(1, 2.0, 6.0, 4.0, 3.0)], 15.0)
    close = out["ranges"]["close"]
    assert close["n_trials"] == 2 and close["n"] == 20
    assert close["stereo_mm"] == pytest.approx(3.0) and close["od_fusion_mm"] == pytest.approx(4.0)
    assert close["map_mm"] == pytest.approx(2.0)
    lo, hi = close["map_ci95"]
    assert 1.0 <= lo <= 2.0 <= hi <= 3.0
    assert close["map_wins"] == 1  # trial 1: MAP 3.0 is not below stereo 2.0
    assert out["ranges"]["long"]["n_trials"] == 0 and out["ranges"]["long"]["map_mm"] is None
    assert out["goals"] == {"map_below_both_close": True, "map_below_both_medium": True,
                            "weighted_at_or_below_better_single": True}
    assert out["occlusion"]["weighted_wins"] == 2
    # paired margins below the better single sensor on the means: close, stereo (3.0) - MAP (2.0) per trial 3 and -1
    assert close["margin_vs"] == "stereo" and close["margin_mm"] == pytest.approx(1.0)
    assert close["margin_ci95"][0] == pytest.approx(-1.0) and close["margin_ci95"][1] == pytest.approx(3.0)
    assert out["occlusion"]["margin_vs"] == "od_fusion" and out["occlusion"]["margin_mm"] == pytest.approx(2.0)
    assert out["ranges"]["long"]["margin_mm"] is None
    assert "+1.000 mm below stereo [-1.000, +3.000]" in trials.format_trials(out)
    worse = trials.summarise_trials([_fake(0, 4.0, 2.0, 3.0, 2.5, occ=(30.0, 8.0, 9.0, 12.0))], 15.0)
    assert worse["goals"]["map_below_both_close"] is False
    assert worse["goals"]["weighted_at_or_below_better_single"] is False


QUICK = dataclasses.replace(TmfSettings(), pause_s=1.0)  # 1 s pauses: the static ranges end at tick 50
QUICK_TICKS = 50


@pytest.fixture(scope="module")
def two_stances() -> dict:
    return trials.run_trials(2, max_ticks=QUICK_TICKS, jobs=2, settings=QUICK, progress=False)


def test_trials_do_not_depend_on_the_number_of_jobs():
    one = trials.run_trials(2, max_ticks=6, jobs=1, settings=QUICK, progress=False)
    two = trials.run_trials(2, max_ticks=6, jobs=2, settings=QUICK, progress=False)
    assert one["trials"]["per_trial"] == two["trials"]["per_trial"]
    assert one["ranges"]["long"]["n_trials"] == 2 and one["ranges"]["long"]["n"] == 12
    assert [t["seed"] for t in one["trials"]["per_trial"]] == [32, 33]


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError, match="trials must be at least 1"):
        trials.run_trials(0)
    with pytest.raises(ValueError, match="stance_sd_deg"):
        trials.run_trials(1, stance_sd_deg=float("nan"))
    with pytest.raises(ValueError, match="jobs must be at least 1"):
        trials.run_trials(1, jobs=0)
    with pytest.raises(ValueError, match="first trial"):
        trials.run_trials(1, first=-1)


def test_first_trial_draws_fresh_stances():
    out = trials.run_trials(1, max_ticks=3, jobs=1, progress=False, first=5)
    (only,) = out["trials"]["per_trial"]
    assert only["trial"] == 5 and only["seed"] == 37 and out["trials"]["first"] == 5
    assert "trials 5-5" in trials.format_trials(out)


# Trials 0 and 1 with 1 s pauses, the static ranges: the means over the two (mm), measured. The runs are
# deterministic, so a change of more than 5 % (or 0.005 mm) is a change of the estimators, the fusion or the scenario.
TWO_STANCES_MM = {
    "close": {"stereo_features": 7.403, "stereo": 0.1397, "od_fusion": 0.7292, "average": 0.3963, "map": 0.1958},
    "medium": {"stereo_features": 9.224, "stereo": 0.6773, "od_fusion": 2.113, "average": 1.395, "map": 0.7521},
    "long": {"stereo_features": 12.26, "stereo": 0.1270, "od_fusion": 0.6013, "average": 0.3497, "map": 0.4993},
}


def test_legs_stereo_and_map_over_stances(two_stances):
    """Trials 0 and 1, the static ranges with 1 s pauses. Over eight stances with the scenario's 5 s pauses (`make
    experiment-tmf`: experiments.tmf.checks stances) stereo from the legs' midpoint is over a hundred times better
    than the paper's median of the features at close range and 25-30 times at medium and long range (measured: 0.12
    / 0.42 / 0.79 mm against 25.7 / 13.0 / 19.6), the O-D fusion 0.51 / 1.58 / 0.56 mm. MAP beats both at medium and
    long range (0.37 and 0.47 mm); at close range stereo is four times better than the O-D fusion, and MAP (0.13 mm)
    stays near it without beating it. Two stances are two samples of that: here the legs' stereo is over ten times
    better than the features and MAP better than the O-D fusion at every range, and at close range MAP stays within
    a tenth of the O-D fusion's error of stereo; but in these two MAP is not below stereo at medium and long range
    (their stereo errors, 0.68 and 0.13 mm, are small draws), which only the means over more stances show."""
    for name, want in TWO_STANCES_MM.items():
        e = two_stances["ranges"][name]
        assert e["n_trials"] == 2 and e["n"] >= 20  # 10 static ticks per stance and range
        for method, mm in want.items():
            assert e[f"{method}_mm"] == pytest.approx(mm, rel=0.05, abs=0.005), (name, method, e[f"{method}_mm"])
        assert e["stereo_mm"] < 0.1 * e["stereo_features_mm"]
        assert e["map_mm"] < e["od_fusion_mm"]
    close = two_stances["ranges"]["close"]
    assert close["stereo_mm"] < close["od_fusion_mm"]
    assert close["map_mm"] - close["stereo_mm"] < 0.1 * close["od_fusion_mm"]
    assert [t["seed"] for t in two_stances["trials"]["per_trial"]] == [32, 33]


def test_stance_claims_of_the_long_check():
    """`make experiment-tmf` judges eight stances by checks.stance_claims: a summary that meets the claims passes, one
    where MAP loses to the O-D fusion fails on that claim and on the goals."""

    def summary(map_mm: float) -> dict:
        e = {"n_trials": 8, "stereo_features_mm": 20.0, "stereo_mm": 0.5, "od_fusion_mm": 1.5, "average_mm": 0.9,
             "map_mm": map_mm}
        return {"ranges": {n: dict(e) for n in ("close", "medium", "long")},
                "goals": {f"map_below_both_{n}": map_mm < 0.5 for n in ("medium", "long")}}

    claim = checks.Claims()
    checks.stance_claims(claim, summary(0.4), min_trials=7)
    assert not claim.failed, claim.failed
    checks.stance_claims(claim, summary(1.6), min_trials=7)
    assert any("below the O-D fusion" in f for f in claim.failed) and any("MAP below both" in f for f in claim.failed)


def test_plot_shows_every_panel(tmp_path):
    from experiments.tmf.plot_trials import draw_trials, write_trials_plot

    out = trials.summarise_trials([_fake(0, 4.0, 2.0, 3.0, 1.0), _fake(1, 20.0, 6.0, 4.0, 3.0)], 15.0)
    img = draw_trials(out)
    assert img.ndim == 3 and img.shape[1] == 4 * 340 and img.shape[0] > 360
    assert (img < 250).mean() > 0.02  # drawn, not blank
    write_trials_plot(out, str(tmp_path / "t.png"))
    assert (tmp_path / "t.png").stat().st_size > 1000
    with pytest.raises(OSError, match="could not write"):
        write_trials_plot(out, str(tmp_path / "missing" / "t.png"))


def test_cli_refuses_bad_trial_options(capsys):
    import argparse

    from experiments.tmf import cli

    p = argparse.ArgumentParser()
    cli.add_arguments(p)
    assert cli.run(p.parse_args(["--trials", "0"])) == 2
    assert cli.run(p.parse_args(["--trials", "2", "--plot", "out.txt"])) == 2
    assert cli.run(p.parse_args(["--plot", "out.png"])) == 2
    err = capsys.readouterr().err
    assert "--trials" in err and "expected a .png" in err and "--plot needs --trials" in err


def test_a_missing_side_figure_does_not_drop_the_trial():
    """The paper's stereo (the features' median) gives nothing where a close person shows too few features; the goals
    compare stereo, the O-D fusion and MAP, so that trial still counts for them, and the paper's figure says over
    how many trials it is."""
    short = _fake(1, 2.0, 6.0, 4.0, 3.0)
    short["ranges"]["close"]["stereo_features_mm"] = None
    out = trials.summarise_trials([_fake(0, 4.0, 2.0, 3.0, 1.0), short], 15.0)
    close = out["ranges"]["close"]
    assert close["n_trials"] == 2 and close["stereo_mm"] == pytest.approx(3.0)
    assert close["stereo_features_mm"] == pytest.approx(16.0) and close["stereo_features_n_trials"] == 1
    assert out["ranges"]["medium"]["stereo_features_n_trials"] == 2
    assert "paper stereo over fewer trials" in trials.format_trials(out) and "close 1/2" in trials.format_trials(out)
