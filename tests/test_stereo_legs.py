"""The legs' silhouette triangulation, against pairs rendered analytically from two known vertical cylinders and
against the simulator's person (whose legs' midpoint is the actor's position)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.frames import CameraInfo
from perception.stereo_legs import fit_legs
from perception.stereo_thermal import StereoConfig, locate_person

FX, CX, W, H, B = 686.0, 319.5, 640, 480, 0.2
WARM, COLD = 180.0, 60.0
SUB = 16  # sub-samples per pixel column: the silhouette edges are anti-aliased, as in a real (or the simulated) image


def _render(legs: list[tuple[float, float, float]], cam_x: float, noise_seed: int | None = 0) -> np.ndarray:
    """A level pinhole camera at (cam_x, 0) looking along +z: each column warm where its ray meets a cylinder
    (x, z, radius), for every row; the coverage of each pixel column is its sub-samples' mean."""
    u = (np.arange(W * SUB) + 0.5) / SUB - 0.5  # sub-sample centres, pixel centres at integers
    d = np.stack([(u - CX) / FX, np.ones_like(u)], axis=1)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    hit = np.zeros(len(u), bool)
    for x, z, r in legs:
        c = np.array([x - cam_x, z])
        t = d @ c
        hit |= (t > 0) & (np.linalg.norm(c[None, :] - t[:, None] * d, axis=1) < r)
    cover = hit.reshape(W, SUB).mean(axis=1)
    row = COLD + (WARM - COLD) * cover
    img = np.repeat(row[None, :], H, axis=0)
    if noise_seed is not None:
        img = img + np.random.default_rng(noise_seed).normal(0.0, 1.0, img.shape)
    return np.clip(np.round(img), 0, 255).astype(np.uint8)


def _pair(legs, seed: int = 0):
    return _render(legs, 0.0, seed), _render(legs, B, seed + 1)


def _box(legs, margin_px: float = 6.0):
    us = [CX + FX * (x + s * r) / z for x, z, r in legs for s in (-1, 1)]
    x0 = max(min(us) - margin_px, 0.0)
    return (x0, 40.0, min(max(us) + margin_px, W - 1.0) - x0, H - 41.0)


@pytest.mark.parametrize("legs", [
    [(-0.10, 1.30, 0.065), (0.10, 1.30, 0.065)],  # facing the camera at 1.3 m
    [(-0.09, 1.72, 0.065), (0.09, 1.66, 0.065)],  # turned, at 1.7 m
    [(-0.05, 2.95, 0.07), (0.14, 3.05, 0.06)],  # farther, unequal legs
])
def test_axes_and_radii_of_two_cylinders(legs):
    left, right = _pair(legs)
    z_hint = float(np.mean([z for _, z, _ in legs])) * 1.04  # a first range 4 % off, as the features' can be
    fit = fit_legs(left, right, _box(legs), FX, CX, B, z_hint)
    assert fit is not None
    want = np.array([[x, z] for x, z, _ in legs])
    assert np.abs(fit.axes_xz - want).max() < 2e-3 * want[:, 1].max(), fit.axes_xz
    assert fit.radii_m == pytest.approx([r for *_, r in legs], abs=1.5e-3)
    assert fit.centre_xz == pytest.approx(want.mean(axis=0), abs=2e-3 * want[:, 1].max())
    assert fit.n_rows >= 8 and fit.n_right_edges == 4


def test_close_range_left_leg_cut_by_the_right_image_border():
    # at 0.76 m the disparity is ~180 px: the right camera loses the left leg's outer edge past its image border,
    # and the remaining right edge alone fixes that leg's range
    legs = [(-0.094, 0.727, 0.065), (0.093, 0.799, 0.065)]
    left, right = _pair(legs)
    fit = fit_legs(left, right, _box(legs), FX, CX, B, 0.79)
    assert fit is not None
    assert fit.n_right_edges == 3
    assert np.abs(fit.axes_xz - np.array([[x, z] for x, z, _ in legs])).max() < 1.5e-3


def test_no_two_legs_gives_none():
    one = [(0.0, 1.3, 0.065)]  # one leg (the other hidden behind it)
    left, right = _pair(one)
    assert fit_legs(left, right, _box(one), FX, CX, B, 1.3) is None
    legs = [(-0.1, 1.3, 0.065), (0.1, 1.3, 0.065)]
    left, right = _pair(legs)
    blank = np.full_like(right, int(COLD))  # the right camera sees nothing: no right edge pairs
    assert fit_legs(left, blank, _box(legs), FX, CX, B, 1.3) is None
    # a first range far off (30 %): the right edges are not where it predicts, nothing pairs
    assert fit_legs(left, right, _box(legs), FX, CX, B, 1.3 * 1.6) is None


@settings(max_examples=25, deadline=None)
@given(x=st.floats(-0.4, 0.4), z=st.floats(1.0, 3.0), turn=st.floats(-0.6, 0.6))
def test_centre_is_the_legs_midpoint_for_any_stance(x, z, turn):
    # property: a person turned by ``turn`` rad at (x, z), legs 0.1 m either side of the centre
    c, s = math.cos(turn), math.sin(turn)
    legs = [(x - 0.1 * c, z - 0.1 * s, 0.065), (x + 0.1 * c, z + 0.1 * s, 0.065)]
    left, right = _pair(legs, seed=3)
    box = _box(legs)
    fit = fit_legs(left, right, box, FX, CX, B, z)
    cols = {cam_x: [CX + FX * (lx - cam_x + sg * r) / lz for lx, lz, r in legs for sg in (-1, 1)] for cam_x in (0.0, B)}
    clear = all(min(c) >= 12.0 and max(c) <= W - 12.0 and c[2] - c[1] >= 10.0 for c in cols.values())
    if clear:  # two whole legs in both images, with room for their edges' area windows: a fit
        assert fit is not None
    if fit is not None:  # whenever there is a fit, it is right
        assert fit.centre_xz == pytest.approx([x, z], abs=2e-3 * z)


def test_locate_person_legs_centre_and_fallback():
    info = CameraInfo(name="ir_left", width=W, height=H, fx=FX, fy=FX, cx=CX, cy=239.5, model="pinhole")
    legs = [(-0.09, 1.72, 0.065), (0.09, 1.66, 0.065)]
    left, right = _pair(legs)
    # texture on the legs so that the features have corners to match (a plain cylinder has none), moved in the right
    # image by the legs' disparity as if painted on them
    rng = np.random.default_rng(5)
    spots = rng.integers(0, 2, (H // 8, W // 8)).repeat(8, 0).repeat(8, 1)[:H, :W] * 25
    shift = int(round(FX * B / 1.69))
    for img, pattern in ((left, spots), (right, np.roll(spots, -shift, axis=1))):
        warm = img > 120
        img[warm] = np.clip(img[warm].astype(int) - pattern[warm], 0, 255)
    feats = locate_person(left, right, _box(legs), info, B, StereoConfig(centre="features"))
    res = locate_person(left, right, _box(legs), info, B, StereoConfig(centre="legs"))
    assert res.valid and feats.valid
    assert res.centre_method == "legs" and res.legs is not None
    assert [res.point_cam[0], res.point_cam[2]] == pytest.approx([0.0, 1.69], abs=3e-3)
    assert res.depth_m == pytest.approx(res.point_cam[2])
    assert res.features_point_cam == pytest.approx(feats.point_cam)
    assert res.features_point_body == pytest.approx(feats.point_body)
    assert feats.centre_method == "features" and feats.legs is None
    # the eq. 6 counts are the features' either way
    assert res.n_inliers == feats.n_inliers
    # an implausible fit (legs 65 mm in radius where at most 50 are allowed) is refused: the features' median stays
    narrow = locate_person(left, right, _box(legs), info, B, StereoConfig(centre="legs", legs_radius_m=(0.02, 0.05)))
    assert narrow.centre_method == "features" and narrow.legs is None
    assert narrow.point_cam == pytest.approx(feats.point_cam)
    # too few features for the paper's median (fewer than min_matches): their disparities still hint the range the
    # legs' edges are paired at, so the legs' midpoint stands alone; the features' stereo is invalid
    few = feats.n_inliers + 1
    alone = locate_person(left, right, _box(legs), info, B, StereoConfig(centre="legs", min_matches=few))
    assert alone.valid and alone.centre_method == "legs" and alone.reason.startswith("ok: the legs' midpoint")
    assert alone.features_point_cam is None and alone.features_point_body is None
    assert alone.point_cam == pytest.approx(res.point_cam)
    assert alone.n_inliers == feats.n_inliers  # the count behind the eq. 6 weight is still the features'
    none = locate_person(left, right, _box(legs), info, B, StereoConfig(centre="features", min_matches=few))
    assert not none.valid and "fewer than min_matches" in none.reason


@pytest.mark.parametrize("kw", [{"centre": "middle"}, {"legs_tolerance": 0.5}, {"legs_tolerance": 0.0},
                                {"legs_min_rows": 0}, {"legs_radius_m": (0.2, 0.1)}, {"legs_spacing_m": (0.0, 1.0)},
                                {"legs_radius_m": 0.1}, {"legs_one_range": 1}])
def test_legs_config_validation(kw):
    with pytest.raises(ValueError, match="StereoConfig"):
        StereoConfig(**kw)


def test_mission_config_chooses_the_stereo_centre():
    from app.config import ConfigError, mission_config
    from app.robot_runner import _ranging

    info = CameraInfo(name="ir_right", width=W, height=H, fx=FX, fy=FX, cx=CX, cy=239.5, model="pinhole")
    for centre in ("features", "legs"):
        cfg = mission_config({"ranging": {"source": "thermal_stereo", "stereo_centre": centre}})
        assert _ranging(cfg, {"ir_right": info}).config.centre == centre
    assert mission_config({}).ranging.stereo_centre == "features"  # the paper's, unless asked
    with pytest.raises(ConfigError) as err:
        mission_config({"ranging": {"stereo_centre": "hips"}})
    assert "ranging.stereo_centre: must be 'features' or 'legs', not 'hips'" in "\n".join(err.value.problems)


def test_flat_or_bordering_runs_never_index_outside_the_image():
    # a warm run touching the image's left border, one a pixel from the right border, and a flat profile beside
    # a run (equal neighbours: the crossing divides by zero): no edge there, and no error
    img = np.full((20, 40), COLD, np.float64)
    img[:, 0:6] = WARM
    img[:, 37:] = WARM
    rows = np.arange(20)
    from perception.stereo_legs import _area_edges

    for first, rising in ((0, True), (37, True), (40, False), (15, True)):
        out = _area_edges(img, rows, np.full(20, first), 120.0, rising)
        assert out.shape == (20,) and np.all(np.isnan(out))
    # the right edge of the run cut by the border is whole: between pixels 5 and 6
    assert _area_edges(img, rows, np.full(20, 6), 120.0, False) == pytest.approx(np.full(20, 5.5))


@given(st.floats(-0.4, 0.4), st.floats(0.6, 3.0), st.floats(0.0, math.pi), st.floats(0.1, 0.4), st.floats(0.03, 0.09))
def test_centre_bearing_is_the_midpoints_from_angles_alone(x, z, psi, spacing, radius):
    """With one radius for both legs, their angular half-widths give their ranges' ratio: the bearing of the axes'
    midpoint follows from the left image's bearings and half-widths alone."""
    from perception.stereo_legs import LegsFit, centre_bearing

    half = 0.5 * spacing * np.array([math.cos(psi), math.sin(psi)])
    axes = np.array([[x, z], [x, z]]) + np.array([half, -half])
    fit = LegsFit(axes_xz=axes, radii_m=np.array([radius, radius]), centre_xz=axes.mean(axis=0), row_px=0.0,
                  n_rows=10, edge_sd_px=0.1, n_right_edges=4)
    assert centre_bearing(fit) == pytest.approx(math.atan2(x, z), abs=1e-9)
    scaled = LegsFit(axes_xz=axes * 1.7, radii_m=fit.radii_m * 1.7, centre_xz=fit.centre_xz * 1.7, row_px=0.0,
                     n_rows=10, edge_sd_px=0.1, n_right_edges=4)
    assert centre_bearing(scaled) == pytest.approx(centre_bearing(fit), abs=1e-9)  # no absolute range needed


def _occlude(right: np.ndarray, u0: float, u1: float) -> np.ndarray:
    """``right`` with a cold, near occluder (a pole) over columns ``u0`` to ``u1``: sharp, whole pixels."""
    out = right.copy()
    out[:, int(round(u0)):int(round(u1))] = int(COLD)
    return out


def _right_cols(leg, cam_x: float = B) -> tuple[float, float]:
    x, z, r = leg
    return CX + FX * (x - cam_x - r) / z, CX + FX * (x - cam_x + r) / z


@pytest.mark.parametrize("hidden", ["edge", "whole"])
def test_a_leg_occluded_in_the_right_image_is_placed_by_its_width(hidden):
    """A pole in front of the right camera cuts (or hides) the right leg there: cut by 6 px, the pole's edge pairs as
    the leg's (within the disparity tolerance) and the leg's width refuses it; the leg the right camera still sees
    ranges both (one radius)."""
    legs = [(-0.10, 2.30, 0.065), (0.09, 2.36, 0.065)]
    left, right = _pair(legs)
    u0, u1 = _right_cols(legs[1])
    right = _occlude(right, u1 - 6.0 if hidden == "edge" else u0 - 8.0, u1 + 30.0)
    fit = fit_legs(left, right, _box(legs), FX, CX, B, 2.3)
    assert fit is not None and fit.ranged == (True, False)
    want = np.array([[x, z] for x, z, _ in legs])
    assert fit.centre_xz == pytest.approx(want.mean(axis=0), abs=3e-3)
    assert fit.widths_px == pytest.approx([FX * 2 * r / z for _, z, r in legs], abs=0.3)  # near enough, off-axis
    assert fit_legs(left, right, _box(legs), FX, CX, B, 2.3, one_range=False) is None
    # without the width test the cut leg's pole edge would range it (and the fit be off by centimetres)
    if hidden == "edge":
        cut = fit_legs(left, right, _box(legs), FX, CX, B, 2.3, width_tolerance_px=1e9)
        assert cut is not None and cut.ranged == (True, True)
        assert np.linalg.norm(cut.centre_xz - want.mean(axis=0)) > 0.01


def test_left_centre_bearing_needs_no_right_image():
    from perception.stereo_legs import centre_bearing, left_centre_bearing

    legs = [(-0.09, 1.72, 0.065), (0.09, 1.66, 0.065)]
    left, right = _pair(legs)
    fit = fit_legs(left, right, _box(legs), FX, CX, B, 1.7)
    assert fit is not None
    bearing = left_centre_bearing(left, _box(legs), FX, CX)
    assert bearing == pytest.approx(centre_bearing(fit), abs=1e-12)
    assert bearing == pytest.approx(0.0, abs=2e-4)  # the midpoint is on the optical axis
    blank = np.full_like(right, int(COLD))  # the right camera sees nothing: no stereo fit, the bearing still
    assert fit_legs(left, blank, _box(legs), FX, CX, B, 1.7) is None
    assert left_centre_bearing(left, _box(legs), FX, CX) == pytest.approx(bearing)
    one = [(0.0, 1.3, 0.065)]
    assert left_centre_bearing(_render(one, 0.0), _box(one), FX, CX) is None  # one leg (the other behind it)


def test_a_leg_ranged_by_one_occluded_edge_is_refused_by_the_radii():
    """At close range the right camera loses the left leg's outer edge past its border, so one right edge ranges that
    leg and no width can vouch for it; a pole cutting that edge by 3 px ranges the leg 2.6 cm short. Its radius then
    disagrees with the other leg's (one radius for both), and the leg is placed by its width, as if hidden."""
    legs = [(-0.094, 0.727, 0.065), (0.093, 0.799, 0.065)]
    left, right = _pair(legs)
    u1 = _right_cols(legs[0])[1]
    right = _occlude(right, u1 - 3.0, u1 + 4.0)
    want = np.array([[x, z] for x, z, _ in legs]).mean(axis=0)
    fit = fit_legs(left, right, _box(legs), FX, CX, B, 0.79)
    assert fit is not None and fit.ranged == (False, True) and fit.n_right_edges == 2
    assert fit.centre_xz == pytest.approx(want, abs=5e-4)
    trusting = fit_legs(left, right, _box(legs), FX, CX, B, 0.79, radius_tolerance_px=1e9)
    assert trusting is not None and trusting.ranged == (True, True)
    assert np.linalg.norm(trusting.centre_xz - want) > 0.01  # 13 mm
    assert abs(math.log(trusting.radii_m[0] / trusting.radii_m[1])) > 0.01  # the radii tell
    assert fit_legs(left, right, _box(legs), FX, CX, B, 0.79, one_range=False) is None


@settings(max_examples=50, deadline=None)
@given(st.floats(0.6, 4.0), st.floats(0.6, 4.0), st.floats(0.04, 0.09), st.floats(-0.05, 0.05))
def test_radius_misfit_is_the_width_the_radii_differ_by(d0, d1, radius, rel):
    """Equal radii at any two ranges agree (0 px); radii ``rel`` apart differ by about ``rel`` of the mean width."""
    from perception.stereo_legs import _radius_misfit_px

    alphas = np.arcsin(np.array([radius / d0, radius * (1.0 + rel) / d1]))
    widths = 2.0 * FX * np.tan(alphas)
    misfit = _radius_misfit_px([d0, d1], alphas, FX)
    assert misfit == pytest.approx(_radius_misfit_px([d1, d0], alphas[::-1], FX))  # either leg first
    assert misfit == pytest.approx(widths.mean() * abs(rel), rel=0.06, abs=1e-9)
    same = np.arcsin(np.array([radius / d0, radius / d1]))
    assert _radius_misfit_px([d0, d1], same, FX) == pytest.approx(0.0, abs=1e-9)
