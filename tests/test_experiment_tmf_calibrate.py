"""Calibration of the TMF noise models (app.experiment_tmf_calibrate): the fits recover known noise, refuse bad
input, and (slow) the committed NoiseModel defaults are what the calibration gives."""

from __future__ import annotations

import argparse
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app import experiment_tmf as tmf
from app.experiment_tmf_calibrate import calibrate, fit_body_offset, fit_pixel_sigma, format_calibration, ray_nees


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
    from app.experiment_tmf_calibrate import fit_width_px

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
    tmf.add_arguments(p)
    assert tmf.run(p.parse_args(["--calibrate", "--trials", "2"])) == 2
    assert tmf.run(p.parse_args(["--calibrate", "--jobs", "0"])) == 2
    err = capsys.readouterr().err
    assert "leave out --trials" in err and "--jobs" in err


@pytest.mark.slow
def test_committed_noise_model_is_the_calibration():
    """The defaults in app/experiment_tmf.py are what `experiment tmf --calibrate` fits (deterministic), and the
    fitted covariances are honest on the calibration stances: mean NEES 2 for both estimators."""
    out = calibrate(progress=False)
    fit, committed = out["fit"], tmf.NoiseModel()
    assert fit["ray_sigma_px"] == pytest.approx(committed.ray_sigma_px, abs=0.005)
    assert fit["ring_sigma_px"] == pytest.approx(committed.ring_sigma_px, abs=0.005)
    assert fit["stereo_body_depth_m"] == pytest.approx(committed.stereo_body_depth_m, abs=5e-5)
    assert fit["stereo_body_lateral_m"] == pytest.approx(committed.stereo_body_lateral_m, abs=5e-5)
    assert fit["legs_disparity_px"] == pytest.approx(committed.legs_disparity_px, abs=5e-4)
    assert fit["legs_column_px"] == pytest.approx(committed.legs_column_px, abs=5e-4)
    assert fit["legs_width_px"] == pytest.approx(committed.legs_width_px, abs=5e-4)
    for name in ("stereo_features", "stereo_legs"):
        assert out["mean_nees_fit"][name] == pytest.approx(2.0, abs=1e-3)
        assert out["mean_nees_current"][name] == pytest.approx(2.0, rel=0.02)
    assert 1.0 < out["mean_nees_fit"]["od_fusion"] < 3.0  # reported, not fitted: both rays' noises propagated
    assert out["n_ticks"] > 800 and all(r["n"] > 100 for r in out["ranges"].values())
    assert out["n_legs_ticks"] > 0.9 * out["n_ticks"]  # the person stands: the stereo pair sees both legs
    assert "ray_sigma_px" in format_calibration(out)
