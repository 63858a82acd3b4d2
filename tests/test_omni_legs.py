"""The legs' midpoint in a ring image (experiments.tmf.omni_legs): the cylinder model against brute-force ray
marching, and the fit against people rendered by the simulator (truth for scoring only)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from experiments.tmf.omni_legs import _union_coverage, cylinder_half_widths, fit_ring_legs
from perception.cameras import project_world


def _marched_half_width(d: float, r: float, s: float) -> float:
    """Independent reference: march rays from the camera in the horizontal plane at fine azimuths and keep those
    that enter the circle before the floor distance ``s``; the widest such azimuth."""
    az = np.linspace(-math.asin(r / d) * 1.2, math.asin(r / d) * 1.2, 4001)
    t = np.linspace(0.0, s, 20001)
    hit = np.zeros(len(az), bool)
    for i, a in enumerate(az):
        x, y = t * math.cos(a), t * math.sin(a)
        hit[i] = bool(np.any((x - d) ** 2 + y**2 <= r * r))
    return float(np.abs(az[hit]).max()) if hit.any() else -1.0


@pytest.mark.parametrize("s", [1.20, 1.25, 1.28, 1.31, 1.40, 3.0])
def test_half_widths_against_ray_marching(s):
    """A leg of 65 mm at 1.3 m: hidden below its foot (s < 1.235), its foot's round front, then its whole width."""
    d, r = 1.3, 0.065
    ref = _marched_half_width(d, r, s)
    got = float(cylinder_half_widths(d, r, np.array([s]))[0])
    if ref < 0:
        assert got == -1.0
    else:
        assert got == pytest.approx(ref, abs=2e-4)  # the marching grid: 1e-4 rad of azimuth, 65 um of range
    assert got <= math.asin(r / d) + 1e-12


@given(st.floats(-0.2, 0.2), st.floats(0.001, 0.2), st.floats(-0.2, 0.2), st.floats(0.001, 0.2))
def test_union_coverage_is_the_union_length(a0, w0, a1, w1):
    """Summed over cells that span the intervals, the coverage is the union's length, whatever the overlap."""
    step = 0.002
    a = np.arange(-0.5, 0.5, step) + step / 2
    lo, hi = np.array([[a0, a1]]), np.array([[a0 + w0, a1 + w1]])
    union = w0 + w1 - max(0.0, min(a0 + w0, a1 + w1) - max(a0, a1))
    cov = _union_coverage(a, step, lo, hi)
    assert np.all((cov >= -1e-12) & (cov <= 1 + 1e-12))
    assert float(cov.sum()) * step == pytest.approx(union, rel=1e-9, abs=1e-12)


def _simulator(supersample: int | None = None):
    """The TMF scenario's simulator; ``supersample``: the cameras' column supersampling instead of their own (4)."""
    from experiments.tmf.experiment import SCENARIO
    from sim_fixtures.scenario import load_scenario, with_column_supersample
    from sim_fixtures.simulator import Simulator

    sc = load_scenario(SCENARIO)
    return Simulator(sc if supersample is None else with_column_supersample(sc, supersample))


@pytest.fixture(scope="module")
def sim():
    return _simulator()


def _view(sim, x, y, heading, moving=False, travelled=0.4):
    poses = {name: tuple(r.spec.start_pose) for name, r in sim.robots.items()}
    bundle = sim.render_view(poses, {"target": (x, y, heading, moving, travelled)})["omni_ir"]
    info = sim.camera_infos()["omni_ir"]["omni"]

    def azimuth(px, py):
        uv, _ = project_world(np.array([[px, py, 0.3]]), bundle.truth.robot_pose, info)
        return math.atan2(uv[0, 1] - info.cy, uv[0, 0] - info.cx)

    cam = np.array(bundle.truth.robot_pose[:2]) + np.array(info.mount_m[:2])
    truth = next(b for b in bundle.truth.boxes["omni"] if b.actor == "target")
    return bundle.images["omni"], info, azimuth(x, y), float(np.hypot(x - cam[0], y - cam[1])), truth.box


def _legs_range_middle_error(image, info, true_az, box) -> float:
    """The ring centre the experiment used before: the middle of the legs' joint azimuth range."""
    from experiments.tmf import experiment as tmf

    u, v = tmf.person_centre(image, box, info, dataclasses.replace(tmf.TmfSettings(), ring_centre="legs_range"))
    return math.degrees(math.remainder(math.atan2(v - info.cy, u - info.cx) - true_az, 2 * math.pi))


STANCES = [  # x, y, heading (radians), moving: the three static ranges facing the stereo robot, turned, mid-stride
    (2.751, 3.0, math.pi, False), (2.35, 3.0, math.pi, False), (1.812, 3.0, math.pi, False),
    (2.751, 3.0, math.pi + 0.45, False), (2.35, 3.0, math.pi - 0.35, False), (1.812, 3.0, math.pi + 0.3, False),
    (3.3, 3.6, 0.9, False), (2.0, 3.4, -0.6, True),
]


def _fit(sim, x, y, heading, moving=False):
    image, info, true_az, rng_m, box = _view(sim, x, y, heading, moving)
    half = math.atan2(0.3 if moving else 0.15, rng_m)  # the legs' azimuth range, as the experiment finds it
    fit = fit_ring_legs(image, info, (true_az - half, true_az + half))
    assert fit is not None, (x, y, heading)
    err = math.degrees(math.remainder(fit.centre_azimuth_rad - true_az, 2 * math.pi))
    return fit, err, (image, info, true_az, rng_m, box)


def test_fit_finds_the_legs_midpoint(sim):
    errs, old_errs, sds = [], [], []
    for x, y, heading, moving in STANCES:
        fit, err, (image, info, true_az, rng_m, box) = _fit(sim, x, y, heading, moving)
        errs.append(err)
        sds.append(math.degrees(fit.centre_sd_rad))
        # the nearer leg's range is seen (its foot's front); a farther leg hidden behind it is not
        assert rng_m - 0.12 < float(fit.ranges_m.min()) < rng_m + 0.02
        assert 0.05 < fit.radius_m < 0.08  # the simulator's legs: 65 mm
        assert fit.rms < 0.15 * fit.contrast
        old_errs.append(_legs_range_middle_error(image, info, true_az, box))
    errs_a, old_a, sds_a = np.abs(errs), np.abs(old_errs), np.array(sds)
    visible = sds_a == 0
    # where both legs show, the midpoint is within a few hundredths of a degree (4 samples per azimuth column);
    # where the farther one hides, within the spread the fit claims for it (uniform: at most sqrt(3) sd)
    assert errs_a[visible].max() < 0.06, errs
    assert np.all(errs_a[~visible] <= np.sqrt(3.0) * sds_a[~visible] + 0.03), (errs, sds)
    assert visible.sum() >= 5
    assert float(np.mean(errs_a)) < 0.4 * float(np.mean(old_a)), (errs, old_errs)


def test_hidden_far_leg_is_flagged(sim):
    """At the medium range as written the hip line is along the ring camera's line of sight: the farther leg hides
    behind the nearer one. Turned by 50 degrees both legs show."""
    hidden, _, _ = _fit(sim, 2.35, 3.0, math.pi)
    assert hidden.far_hidden and hidden.centre_sd_rad > math.radians(0.05)
    shown, err, _ = _fit(sim, 2.35, 3.0, math.pi + math.radians(50))
    assert not shown.far_hidden and shown.centre_sd_rad == 0.0 and abs(err) < 0.06


def test_supersampled_ring_camera_resolves_edges_within_a_column():
    """One panorama sample per azimuth column puts every vertical edge on a column boundary (+-0.18 degrees at 1024
    columns); four samples averaged, as a pixel integrates light, leave the fit a fraction of that."""
    errs = {}
    shifts = np.arange(6) * 0.0015  # a column is 8.5 mm across at 1.4 m: six phases of the edges within it
    for k in (1, 4):
        sim_k = _simulator(k)
        fits = [_fit(sim_k, 2.751 + dx, 3.0, math.pi + 0.8) for dx in shifts]  # turned: both legs show
        assert not any(f.far_hidden for f, _, _ in fits)
        errs[k] = [abs(e) for _, e, _ in fits]
    assert float(np.mean(errs[4])) < 0.5 * float(np.mean(errs[1])), errs
    assert max(errs[4]) < 0.05, errs


def test_refusals(sim):
    image, info, true_az, _, _ = _view(sim, 2.751, 3.0, math.pi)
    with pytest.raises(ValueError, match="omni camera"):
        fit_ring_legs(image, dataclasses.replace(info, model="pinhole"), (0.0, 0.1))
    with pytest.raises(ValueError, match="lo < hi"):
        fit_ring_legs(image, info, (0.2, 0.1))
    with pytest.raises(ValueError, match="lo < hi"):
        fit_ring_legs(image, info, (math.nan, 0.1))
    with pytest.raises(ValueError, match="above the floor"):
        fit_ring_legs(image, dataclasses.replace(info, mount_m=(0.0, 0.0, 0.0)), (0.0, 0.1))
    assert fit_ring_legs(np.full_like(image, 90), info, (true_az - 0.05, true_az + 0.05)) is None  # nothing warm
    away = true_az + math.pi  # the far side of the ring: no person there
    assert fit_ring_legs(image, info, (away - 0.05, away + 0.05)) is None
