"""TMF experiment (Tables IV, V, VII): the first 130 ticks of tmf_two_robots (long and medium range whole, the
start of close range), and the full run (slow) for close range and the occlusion."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest

from app import experiment_tmf as tmf
from perception.triangulation import pixel_ray

N_TICKS = 130  # long range (1701 mm) on ticks 0-50, medium (1300 mm) ~60-110, close (762 mm) from ~119


@pytest.fixture(scope="module")
def result() -> dict:
    return tmf.run_experiment(max_ticks=N_TICKS, progress=False)


@pytest.fixture(scope="module")
def full() -> dict:
    return tmf.run_experiment(progress=False)


def _finite_or_none(v) -> bool:
    return v is None or (isinstance(v, float) and math.isfinite(v))


def test_structure(result):
    assert set(result["ranges"]) == {"close", "medium", "long"}
    for entry in result["ranges"].values():
        for key in ("stereo_mm", "od_fusion_mm", "average_mm", "map_mm", "n"):
            assert key in entry
            assert _finite_or_none(entry[key]) or key == "n"
    for key in ("stereo_mm", "od_fusion_mm", "weighted_mm", "weighted_eq6_mm", "n"):
        assert key in result["occlusion"]
    paper = result["paper"]
    assert paper["table_iv"]["long"]["stereo_mm"] == 75.89
    assert paper["table_v"]["weighted"]["error_mm"] == 42.35
    assert paper["table_vii"]["map"]["long_mm"] == 48.3027
    json.dumps(result)  # JSON-ready


@pytest.mark.parametrize("name", ["close", "medium", "long"])
def test_range_errors(result, name):
    e = result["ranges"][name]
    assert e["n"] >= 5
    for key in ("stereo_mm", "od_fusion_mm", "average_mm", "map_mm", "map_pos_mm"):
        assert math.isfinite(e[key]) and e[key] >= 0.0
    assert e["stereo_mm"] < 100.0  # paper: 75.89 to 84.19 mm
    assert e["od_fusion_mm"] < 150.0
    assert e["map_mm"] <= max(e["stereo_mm"], e["od_fusion_mm"]) + 1e-9
    lo, hi = sorted((e["stereo_mm"], e["od_fusion_mm"]))
    assert e["average_mm"] <= hi + 1e-9


def test_long_and_medium_range_map(result):
    """The first 130 ticks hold the whole long and medium static phases (the full run's figures there)."""
    long, medium = result["ranges"]["long"], result["ranges"]["medium"]
    assert result["goals"]["map_below_both_long"] and result["goals"]["map_below_both_medium"]
    assert long["map_mm"] < min(long["stereo_mm"], long["od_fusion_mm"])  # 0.56 against 1.18 and 1.03 mm
    assert long["map_pos_mm"] < min(long["stereo_pos_mm"], long["od_fusion_pos_mm"])
    # the ring ray through the two fitted legs' midpoint (the middle of their azimuth range gave 5.9 mm at long
    # range, the silhouette's median azimuth 15.7): 1.0 mm. At medium range as written the hip line is along the
    # ring camera's line of sight, the farther leg hides behind the nearer one and the ray is 0.2 degrees off (5.6
    # mm); the fit says so, its covariance grows by that spread, and MAP (0.21 mm) follows stereo (0.37 mm) and
    # still gains from the O-D fusion across it
    assert long["od_fusion_mm"] < 2.0 and medium["od_fusion_mm"] < 8.0
    assert medium["map_mm"] < medium["stereo_mm"] < medium["od_fusion_mm"]
    # the legs' midpoint against the paper's median of the features: 1.2 against 2.8 mm and 0.4 against 6.7 mm in
    # distance, and in 2-D position 1.2 against 73 and 0.4 against 77 mm (the features sit on the near surfaces)
    for e in (long, medium):
        assert e["stereo_legs_fraction"] == 1.0
        assert e["stereo_mm"] < e["stereo_features_mm"] and e["stereo_pos_mm"] < 0.5 * e["stereo_features_pos_mm"]


def test_claimed_covariances_are_honest(result):
    """NEES (truth for scoring only): one stance's errors are a fixed offset, so one run's NEES is one draw of a
    chi-square with 2 degrees of freedom, not its mean; none is beyond its 98th percentile (7.8), and the fused MAP
    covariance is not overconfident (the calibration makes the mean over its 16 stances 2)."""
    for name in ("long", "medium"):
        e = result["ranges"][name]
        assert e["od_fusion_nees"] < 7.8 and e["stereo_nees"] < 7.8  # long: 3.7 and 0.85
        assert e["map_nees"] < 2.0


@pytest.mark.slow
def test_full_run_close_range_and_occlusion(full):
    """Close range: stereo (the legs' midpoint, 0.07 mm; the paper's features 4.9 mm) and the O-D fusion (0.18 mm)
    err on the same side in depth in this stance, so no convex blend of the two beats stereo on the distance error;
    MAP (0.09 mm) stays between them, nearer stereo."""
    close = full["ranges"]["close"]
    assert close["n"] >= 40
    assert close["od_fusion_mm"] < 1.0  # 8.4 mm through the legs' azimuth middle, 19.7 with the silhouette's median
    assert close["map_mm"] < close["od_fusion_mm"] and close["map_mm"] < close["average_mm"]
    assert close["stereo_legs_fraction"] == 1.0 and close["stereo_mm"] < 0.5 < close["stereo_features_mm"]
    assert close["map_mm"] < close["stereo_mm"] + 0.1 and close["map_pos_mm"] < close["stereo_pos_mm"] + 0.1
    assert set(full["goals"]) == {
        "map_below_both_close",
        "map_below_both_medium",
        "map_below_both_long",
        "weighted_at_or_below_better_single",
    }
    # Table V: the pole hides half of the person from ir_right; stereo features drop, the O-D weight rises
    occ = full["occlusion"]
    assert occ["n"] >= 100 and occ["both"]["n"] >= 100
    # the O-D fusion (1.46 mm: the ir_left ray through the legs' midpoint from the left image alone; 3.7 mm through
    # the warm pixels' centre, 19.9 mm with the ring silhouette's median azimuth) is far below stereo (8.2 mm: the
    # legs' midpoint on 63 % of the ticks, 59 % with one leg hidden from ir_right and placed by the widths' ratio,
    # the features' median on the rest), and the eq. 6 blend of the counts alone (1.9 mm) sits between them.
    # Scaled by each sensor's MAP gain per direction (the paper's "MAP estimation proportionally applied"), the
    # weighted position (1.41 mm) takes stereo across its line of sight and beats the O-D fusion
    assert occ["od_fusion_mm"] < 2.0
    assert occ["stereo_one_range_fraction"] > 0.3 and occ["stereo_mm"] < occ["stereo_features_mm"]
    assert occ["weighted_eq6_mm"] < occ["stereo_mm"]
    assert occ["weighted_mm"] <= occ["od_fusion_mm"] and occ["weighted_mm"] < occ["weighted_eq6_mm"]
    assert full["goals"]["weighted_at_or_below_better_single"]
    assert occ["avg_features_stereo"] < occ["avg_features_od"] and occ["mean_w_od"] > 0.6
    assert occ["mean_w_od_map"] > occ["mean_w_od"]


def test_cli_json(capsys):
    p = argparse.ArgumentParser()
    tmf.add_arguments(p)
    assert tmf.run(p.parse_args(["--json", "--max-ticks", "3", "--quiet"])) == 0
    out = capsys.readouterr().out.strip()
    obj = json.loads(out)  # exactly one JSON object
    assert isinstance(obj, dict) and {"ranges", "occlusion", "paper"} <= set(obj)
    assert obj["ticks"] == 3
    assert obj["ranges"]["long"]["n"] == 3


def test_cli_rejects_bad_ticks(capsys):
    p = argparse.ArgumentParser()
    tmf.add_arguments(p)
    assert tmf.run(p.parse_args(["--max-ticks", "0"])) == 2


def test_tables_text(result):
    text = tmf.format_tables(result)
    assert "Table V" in text and "long" in text and "75.9" in text


def _median_azimuth_centre(image, box, info) -> tuple[float, float]:
    """The ring centre used before: the warm pixels' median azimuth (the silhouette's angular middle)."""
    xs, ys = tmf._warm_pixels(image, box)
    dx, dy = xs - info.cx, ys - info.cy
    ref = math.atan2(float(dy.mean()), float(dx.mean()))
    a = ref + float(np.median(np.angle(np.exp(1j * (np.arctan2(dy, dx) - ref)))))
    r = float(np.median(np.hypot(dx, dy)))
    return info.cx + r * math.cos(a), info.cy + r * math.sin(a)


def test_ring_centre_bearing_on_rendered_person(monkeypatch):
    """Truth for scoring only. The person's silhouette in the ring image is not centred on the person's bearing: the
    near end of a body deep along the line of sight subtends more angle (0.6 degrees at long and close range here,
    the cause of the O-D fusion's ~16-20 mm errors). The legs' azimuth middle is off by less (0.2-0.3 degrees: the
    nearer leg subtends more too), and the two fitted cylinders' midpoint by less again, with or without gait; other
    warm things in the box (the stereo robot at close range) stay out."""
    from sim_fixtures.scenario import load_scenario
    from sim_fixtures.simulator import Simulator

    sim = Simulator(load_scenario(tmf.SCENARIO))
    info = sim.camera_infos()["omni_ir"]["omni"]
    poses = {name: tuple(r.spec.start_pose) for name, r in sim.robots.items()}
    rng = np.random.default_rng(7)
    places = [(2.751, 3.0, math.pi, False), (2.35, 3.0, math.pi, False), (1.812, 3.0, math.pi, False)]
    n = 7
    xs, ys = rng.uniform(1.8, 4.5, n), rng.uniform(2.2, 4.5, n)
    draws = (xs, ys, rng.uniform(-math.pi, math.pi, n), rng.integers(0, 2, n))
    places += [(x, y, h, bool(m)) for x, y, h, m in zip(*draws, strict=True)]

    def legs_range(image, box, info_):
        with monkeypatch.context() as m:
            m.setattr(tmf, "RING_CENTRE", "legs_range")
            return tmf.person_centre(image, box, info_)

    errs: dict[str, list[float]] = {"cylinders": [], "legs": [], "median": []}
    for x, y, heading, moving in places:
        bundle = sim.render_view(poses, {"target": (x, y, heading, moving, 0.4)})["omni_ir"]
        truth = next(b for b in bundle.truth.boxes["omni"] if b.actor == "target")
        assert truth.box is not None and truth.visible_fraction > 0.9
        for name, fn in (("cylinders", tmf.person_centre), ("legs", legs_range), ("median", _median_azimuth_centre)):
            u, v = fn(bundle.images["omni"], truth.box, info)
            ray = pixel_ray(u, v, info, bundle.truth.robot_pose)
            true = math.atan2(y - ray.origin[1], x - ray.origin[0])
            bearing = math.atan2(ray.direction[1], ray.direction[0])
            errs[name].append(math.degrees(math.remainder(bearing - true, 2 * math.pi)))
    cyl, legs, median = np.abs(errs["cylinders"]), np.abs(errs["legs"]), np.abs(errs["median"])
    assert median[0] > 0.45 and median[2] > 0.45  # the perspective bias at the long and close static ranges
    assert legs[:3].max() < 0.4  # the static ranges: 0.23, 0.09, 0.30
    assert legs.max() < 1.0  # mid-stride the legs are 0.3 m apart along the walk: up to ~0.7 degrees
    assert np.sqrt(np.mean(legs**2)) < 0.7 * np.sqrt(np.mean(median**2))  # 0.29 against 0.56 degrees here
    assert np.sqrt(np.mean(cyl**2)) < 0.6 * np.sqrt(np.mean(legs**2)), (errs["cylinders"], errs["legs"])


@pytest.mark.slow
def test_od_right_merged_by_covariance_intersection():
    """With the O-D x ir_right triangulation as a third source (correlated with the O-D fusion through the shared
    O-D ray, so the two are merged by covariance intersection before MAP), MAP uses it at every range. Its ir_right
    ray goes through the warm pixels' centre (only ir_left's goes through the legs' midpoint), so it helps at long
    range only (measured: 0.98 mm against 1.18 / 1.03) and hurts at close and medium range (4.5 and 3.2 mm): it
    stays off by default."""
    from app.experiment_tmf import run_experiment

    out = run_experiment(progress=False, od_right=True)
    assert out["goals"]["map_below_both_long"]
    assert all(e["map_uses_od_right"] > 0 for e in out["ranges"].values())
    assert out["ranges"]["long"]["map_mm"] < min(out["ranges"]["long"]["stereo_mm"],
                                                 out["ranges"]["long"]["od_fusion_mm"])


def test_stereo_covariance_lies_along_the_line_of_sight():
    """A disparity error moves the stereo point along its ray, not along the optical axis: 16 degrees off the axis
    (the occlusion here) the depth axis of the covariance is the line of sight."""
    from perception.frames import CameraInfo

    info = CameraInfo(name="ir_left", width=640, height=480, fx=686.0, fy=686.0, cx=319.5, cy=239.5,
                      model="pinhole", yaw_rad=0.1)
    pose = (1.0, 2.0, 0.3)
    bearing = math.radians(16.0)  # to the right of the optical axis
    cov = tmf._stereo_cov((0.004, 0.0002), (0.002, 0.0001), info, pose, bearing)
    vals, vecs = np.linalg.eigh(cov)
    along = vecs[:, 1]
    th = 0.3 + 0.1 - bearing  # world angle of the line of sight (x right in the camera is to the robot's right)
    assert abs(along @ np.array([math.cos(th), math.sin(th)])) == pytest.approx(1.0, abs=1e-9)
    assert vals[1] == pytest.approx(0.004**2 + 0.002**2 + tmf.COV_FLOOR_M2)
    on_axis = tmf._stereo_cov((0.004, 0.0002), (0.002, 0.0001), info, pose)
    assert abs(np.linalg.eigh(on_axis)[1][:, 1] @ np.array([math.cos(0.4), math.sin(0.4)])) == pytest.approx(1.0)


def test_one_range_depth_noise():
    """Both legs ranged: nothing added. One: the hidden leg's range is the ranged one's times the widths' ratio, so
    its noise is that ratio's, halved at the midpoint."""
    from perception.stereo_legs import LegsFit

    axes = np.array([[-0.1, 2.3], [0.1, 2.4]])
    kw = dict(axes_xz=axes, radii_m=np.array([0.065, 0.065]), centre_xz=axes.mean(axis=0), row_px=300.0, n_rows=40,
              edge_sd_px=0.05, n_right_edges=2, widths_px=np.array([38.8, 37.2]))
    assert tmf._one_range_sd(LegsFit(**kw), 0.1) == 0.0
    sd = tmf._one_range_sd(LegsFit(**{**kw, "ranged": (True, False)}), 0.1)
    assert sd == pytest.approx(0.5 * float(np.hypot(0.1, 2.4)) * math.hypot(0.1 / 38.8, 0.1 / 37.2))
    assert 1e-3 < sd < 1e-2  # millimetres at 2.4 m: the widths are ~38 px, each known to a tenth of a pixel
    with pytest.raises(ValueError, match="legs_width_px"):
        tmf.NoiseModel(legs_width_px=-0.01)
