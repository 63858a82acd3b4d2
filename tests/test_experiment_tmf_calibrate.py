"""Calibration of the TMF noise models (experiments.tmf.calibrate): the fits recover known noise, refuse bad
input, and a short calibration (two stances, 1 s pauses) is near the committed NoiseModel. That the committed model
is what the whole calibration (16 stances) fits is `make experiment-tmf` (experiments.tmf.checks calibration)."""

from __future__ import annotations

import argparse
import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from experiments.tmf import cli
from experiments.tmf import experiment as tmf
from experiments.tmf.calibrate import calibrate, fit_body_offset, fit_pixel_sigma, format_calibration, ray_nees


def test_body_offset_recovers_a_known_offset():
    rng = np.random.default_rng(3)
    own = rng.uniform(0.5e-3, 3e-3, 20000) ** 2  # the features' own variances, 0.5-3 mm
    errors = rng.normal(0.0, np.sqrt(own + 0.02**2))  # plus a 20 mm body-point offset
    b = fit_body_offset(errors, own)
    assert b == pytest.approx(0.02, rel=0.03)
    assert np.mean(errors**2 / (own + b * b)) == pytest.approx(1.0, abs=1e-6)


def test_scaled_offset_recovers_a_pixel_noise():
    # the legs' model: b pixels of disparity noise, g = z^2 / (f B) metres per pixel, z from 0.7 to 3 m
    rng = np.random.default_rng(5)
    z = rng.uniform(0.7, 3.0, 20000)
    g = z * z / (686.0 * 0.2)
    own = np.full_like(z, 1e-4**2)
    errors = rng.normal(0.0, np.sqrt(own + (0.25 * g) ** 2))
    b = fit_body_offset(errors, own, g)
    assert b == pytest.approx(0.25, rel=0.03)
    assert np.mean(errors**2 / (own + (b * g) ** 2)) == pytest.approx(1.0, abs=1e-6)
    with pytest.raises(ValueError, match="scales"):
        fit_body_offset([1.0], [1.0], [0.0])
    with pytest.raises(ValueError, match="as many errors"):
        fit_body_offset([1.0], [1.0], [1.0, 2.0])


def test_body_offset_is_zero_when_the_own_variance_is_honest_or_pessimistic():
    rng = np.random.default_rng(4)
    own = np.full(5000, 0.01**2)
    assert fit_body_offset(rng.normal(0.0, 0.005, 5000), own) == 0.0


@settings(max_examples=60, deadline=None)
@given(errors=st.lists(st.floats(-0.5, 0.5), min_size=1, max_size=30),
       sd=st.lists(st.floats(1e-4, 0.1), min_size=30, max_size=30))
def test_body_offset_makes_the_mean_nees_one_or_leaves_it_below(errors, sd):
    v = np.square(sd[: len(errors)])
    e = np.asarray(errors)
    b = fit_body_offset(e, v)
    assert b >= 0.0
    m = float(np.mean(e**2 / (v + b * b)))
    assert m == pytest.approx(1.0, abs=1e-4) if b > 0 else m <= 1.0 + 1e-12


def test_pixel_sigma_is_the_rms_without_spread():
    e = np.array([0.1, -0.3, 0.2, 0.0])
    assert fit_pixel_sigma(e) == pytest.approx(float(np.sqrt(np.mean(e**2))), rel=1e-6)
    assert fit_pixel_sigma([0.0, 0.0]) == pytest.approx(1e-3)  # floored


def test_pixel_sigma_leaves_the_spread_its_share():
    e, spread = np.array([0.1, -0.1, 2.0]), np.array([0.0, 0.0, 2.0])  # the third centre's own spread explains it
    sigma = fit_pixel_sigma(e, spread)
    assert float(np.mean(e**2 / (spread**2 + sigma**2))) == pytest.approx(1.0, abs=1e-6)
    assert sigma < fit_pixel_sigma(e)


def test_ray_nees_adds_the_three_parts():
    eye = np.eye(2).ravel()
    row = np.array([[1.0, 2.0, *(2.0 * eye), *(3.0 * eye), *(1.0 * eye)]])
    # covariance 2 * 0.5^2 + 3 * 1^2 + 1 = 4.5 (+ the 1e-10 floor) on both axes: NEES (1 + 4) / 4.5
    assert ray_nees(row, 0.5, 1.0)[0] == pytest.approx(5.0 / 4.5, rel=1e-6)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="as many errors"):
        fit_body_offset([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="as many errors"):
        fit_body_offset([], [])
    with pytest.raises(ValueError, match="variances finite and > 0"):
        fit_body_offset([1.0], [0.0])
    with pytest.raises(ValueError, match="finite"):
        fit_body_offset([math.nan], [1.0])
    with pytest.raises(ValueError, match="as many errors"):
        fit_pixel_sigma([])
    with pytest.raises(ValueError, match="finite"):
        fit_pixel_sigma([math.nan])


def test_noise_model_refuses_bad_values():
    for kw in ({"ray_sigma_px": 0.0}, {"ray_sigma_px": math.inf}, {"ring_sigma_px": 0.0},
               {"stereo_body_depth_m": -0.01}, {"stereo_body_lateral_m": True}, {"stereo_body_depth_m": "0.01"},
               {"legs_disparity_px": -0.1},
               {"legs_column_px": math.nan}):
        with pytest.raises(ValueError, match="NoiseModel"):
            tmf.NoiseModel(**kw)


def test_width_noise_recovers_known_pixel_noise():
    """Widths drawn with 0.12 px of noise at 30-120 px: the radii's log ratio gives the noise back."""
    from experiments.tmf.calibrate import fit_width_px

    rng = np.random.default_rng(3)
    w = rng.uniform(30.0, 120.0, (4000, 2))
    seen = w + rng.normal(0.0, 0.12, w.shape)
    radii = 0.065 * seen / w  # one true radius; each seen width scales its leg's radius
    assert fit_width_px(np.concatenate([radii, seen], axis=1)) == pytest.approx(0.12, rel=0.05)
    assert fit_width_px([[0.065, 0.065, 40.0, 40.0]]) == 1e-3  # floored
    for bad in ([], [[0.065, 0.0, 40.0, 40.0]], [[0.065, math.nan, 40.0, 40.0]]):
        with pytest.raises(ValueError, match="radii"):
            fit_width_px(bad)


def test_cli_refuses_calibrate_with_trials(capsys):
    p = argparse.ArgumentParser()
    cli.add_arguments(p)
    assert cli.run(p.parse_args(["--calibrate", "--trials", "2"])) == 2
    assert cli.run(p.parse_args(["--calibrate", "--jobs", "0"])) == 2
    err = capsys.readouterr().err
    assert "leave out --trials" in err and "--jobs" in err


# The short calibration: trials 1000 and 1001 (the first two of the sixteen), the person pausing 1 s instead of 5 s,
# their static ranges (ticks 0-49): 62 ticks. Its fit, measured when the committed model was fitted; deterministic,
# so any change of more than 5 % is a change of the estimators, the calibration or the scenario.
SHORT_FIT = {"ray_sigma_px": 0.07205, "ring_sigma_px": 0.08906, "stereo_body_depth_m": 0.009765,
             "stereo_body_lateral_m": 0.01411, "legs_disparity_px": 0.03588, "legs_column_px": 0.05338,
             "legs_width_px": 0.1006}
# Two stances are two samples of each body offset and edge bias: their fit is within a factor of 2 of the sixteen
# stances' (the committed model; the largest ratio here is stereo_body_lateral_m's, 0.0240 against 0.0141: 1.70)
SHORT_FACTOR = 2.0


def test_short_calibration_is_near_the_committed_noise_model():
    out = calibrate(trials=(1000, 1001), max_ticks=50, progress=False, jobs=2,
                    settings=dataclasses.replace(tmf.TmfSettings(), pause_s=1.0))
    fit, committed = out["fit"], tmf.NoiseModel()
    assert out["n_ticks"] == 62 and out["n_legs_ticks"] == 62  # the person stands: the stereo pair sees both legs
    assert all(r["n"] >= 20 for r in out["ranges"].values())
    for name, short in SHORT_FIT.items():
        assert fit[name] == pytest.approx(short, rel=0.05), name
        assert 1 / SHORT_FACTOR < fit[name] / getattr(committed, name) < SHORT_FACTOR, name
    for name in ("stereo_features", "stereo_legs"):
        assert out["mean_nees_fit"][name] == pytest.approx(2.0, abs=1e-3)
        assert 1.5 < out["mean_nees_current"][name] < 2.5  # the committed model on these two: 1.76 and 1.84
    assert 1.0 < out["mean_nees_fit"]["od_fusion"] < 3.0 and out["mean_nees_current"]["od_fusion"] < 4.0  # 3.1
    text = format_calibration(out)
    assert "ray_sigma_px" in text and "trials 1000-1001" in text
