"""TMF experiment (experiments.tmf.experiment; Tables IV, V, VII): tmf_two_robots with the person pausing 1 s instead
of 5 s (TmfSettings.pause_s: the same stances and walk), its first 90 ticks: the three static ranges whole and the
start of the occlusion. The whole runs, whose figures the README quotes, are `make experiment-tmf`
(experiments.tmf.checks), with the same claims (checks.scenario_claims, checks.od_right_claims)."""

from __future__ import annotations

import argparse
import ast
import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from experiments.tmf import checks, cli
from experiments.tmf import experiment as tmf
from perception.triangulation import pixel_ray

QUICK = dataclasses.replace(tmf.TmfSettings(), pause_s=1.0)
# 1 s pauses: long range (1701 mm) on ticks 0-10, medium (1300 mm) 18-28, close (762 mm) 39-49, the occlusion from 64
N_TICKS = 90


@pytest.fixture(scope="module")
def result() -> dict:
    return tmf.run_experiment(max_ticks=N_TICKS, progress=False, settings=QUICK)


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
    assert e["n"] >= 8
    for key in ("stereo_mm", "od_fusion_mm", "average_mm", "map_mm", "map_pos_mm"):
        assert math.isfinite(e[key]) and e[key] >= 0.0
    assert e["stereo_mm"] < 100.0  # paper: 75.89 to 84.19 mm
    assert e["od_fusion_mm"] < 150.0
    assert e["map_mm"] <= max(e["stereo_mm"], e["od_fusion_mm"]) + 1e-9
    lo, hi = sorted((e["stereo_mm"], e["od_fusion_mm"]))
    assert e["average_mm"] <= hi + 1e-9


def test_long_and_medium_range_map(result):
    """With 1 s pauses the figures are within a few hundredths of a millimetre of the full run's (README: long 1.18 /
    1.03 / 0.56 mm, here 1.21 / 1.04 / 0.56)."""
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


def test_close_range_and_occlusion(result):
    """Close range: stereo (the legs' midpoint, 0.06 mm; the paper's features 4.9 mm) and the O-D fusion (0.17 mm)
    err on the same side in depth in this stance, so no convex blend of the two beats stereo on the distance error;
    MAP (0.09 mm) stays between them, nearer stereo. The occlusion's first 26 ticks (the full run: 140)."""
    full = result
    close = full["ranges"]["close"]
    assert close["n"] >= 8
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
    assert occ["n"] >= 20 and occ["both"]["n"] >= 20
    # the full run's figures (here, over the first 26 occlusion ticks: 0.53, 8.6, 2.3 and 0.47 mm): the O-D fusion
    # (1.46 mm: the ir_left ray through the legs' midpoint from the left image alone; 3.7 mm through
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


# The short run's figures (mm), measured when the README's were. The run is deterministic, so a change of more than
# 5 % (or 0.005 mm) is a change of the estimators, the fusion or the scenario; e.g. the scalar MAP shares
# (TmfSettings.weighted_gains=False) give 0.515 mm weighted, the legs' azimuth middle in the ring image
# (ring_centre="legs_range") 6.2 mm O-D fusion at long range.
SHORT_RUN_MM = {
    "close": {"stereo_features": 4.916, "stereo": 0.0598, "od_fusion": 0.1741, "average": 0.1169, "map": 0.0854},
    "medium": {"stereo_features": 5.462, "stereo": 0.3734, "od_fusion": 5.304, "average": 2.466, "map": 0.2138},
    "long": {"stereo_features": 2.945, "stereo": 1.205, "od_fusion": 1.042, "average": 0.0843, "map": 0.5623},
    "occlusion": {"stereo_features": 52.33, "stereo": 8.590, "od_fusion": 0.5320, "weighted": 0.4730,
                  "weighted_eq6": 2.261},
}


def test_short_run_figures(result):
    for name, want in SHORT_RUN_MM.items():
        got = result["occlusion"] if name == "occlusion" else result["ranges"][name]
        for method, mm in want.items():
            assert got[f"{method}_mm"] == pytest.approx(mm, rel=0.05, abs=0.005), (name, method, got[f"{method}_mm"])


def test_the_long_checks_claims_hold_on_the_short_run(result):
    """`make experiment-tmf` makes these claims on the whole run (experiments.tmf.checks)."""
    claim = checks.Claims()
    checks.scenario_claims(claim, result, min_ticks=8, min_occlusion=20)
    assert not claim.failed, claim.failed


def test_od_right_merged_by_covariance_intersection():
    """With the O-D x ir_right triangulation as a third source (correlated with the O-D fusion through the shared
    O-D ray, so the two are merged by covariance intersection before MAP), MAP uses it on every long-range tick. Its
    ir_right ray goes through the warm pixels' centre (only ir_left's goes through the legs' midpoint), so over the
    whole run (`make experiment-tmf`: experiments.tmf.checks od-right) it helps at long range only (0.98 mm against
    1.18 / 1.03) and hurts at close and medium range (4.5 and 3.2 mm): it stays off by default."""
    out = tmf.run_experiment(progress=False, settings=dataclasses.replace(QUICK, use_od_right=True), max_ticks=11)
    long = out["ranges"]["long"]
    assert long["n"] == 11 and long["map_uses_od_right"] == long["n"]
    assert "third source O-D ray x ir_right ray" in " ".join(out["notes"])
    claim = checks.Claims()
    checks.od_right_claims(claim, out, ("long",))
    assert not claim.failed, claim.failed


def test_cli_json(capsys):
    p = argparse.ArgumentParser()
    cli.add_arguments(p)
    assert cli.run(p.parse_args(["--json", "--max-ticks", "3", "--quiet"])) == 0
    out = capsys.readouterr().out.strip()
    obj = json.loads(out)  # exactly one JSON object
    assert isinstance(obj, dict) and {"ranges", "occlusion", "paper"} <= set(obj)
    assert obj["ticks"] == 3
    assert obj["ranges"]["long"]["n"] == 3


def test_cli_rejects_bad_ticks(capsys):
    p = argparse.ArgumentParser()
    cli.add_arguments(p)
    with pytest.raises(SystemExit) as exc:  # argparse refuses it: usage and one line, status 2
        p.parse_args(["--max-ticks", "0"])
    assert exc.value.code == 2 and "--max-ticks" in capsys.readouterr().err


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


def test_ring_centre_bearing_on_rendered_person():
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
        return tmf.person_centre(image, box, info_, dataclasses.replace(tmf.TmfSettings(), ring_centre="legs_range"))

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


def test_settings_refuse_bad_values():
    for kw in ({"centre_method": "median"}, {"ring_centre": "box"}, {"left_centre": "legs_range"},
               {"stereo_centre": "hips"}, {"use_od_right": 1}, {"weighted_gains": "yes"}, {"map_blend": 1.5},
               {"map_blend": True}, {"noise": {"ray_sigma_px": 0.1}}, {"pause_s": 0.0}, {"pause_s": math.inf},
               {"scenario": ""}):
        with pytest.raises(ValueError, match="TmfSettings"):
            dataclasses.replace(tmf.TmfSettings(), **kw)
    with pytest.raises(TypeError, match="TmfSettings"):
        tmf.run_experiment(max_ticks=1, settings={"use_od_right": True})
    with pytest.raises(dataclasses.FrozenInstanceError):
        tmf.TmfSettings().use_od_right = True  # type: ignore[misc]


def test_shorter_pauses_keep_the_walk_and_end_as_long_after_it():
    from sim_fixtures.scenario import load_scenario

    base = load_scenario(tmf.SCENARIO)
    quick = tmf.with_pauses(base, 1.0)
    assert tmf.with_pauses(base, None) is base
    assert quick.target.pause_s == 1.0 and quick.target.start_delay_s == 1.0
    assert quick.target.waypoints_m == base.target.waypoints_m and quick.seed == base.seed
    assert quick.duration_s == pytest.approx(base.duration_s - 4.0 - 4.0 * (len(base.target.waypoints_m) - 1))
    with pytest.raises(ValueError, match="longer than the scenario's own"):
        tmf.with_pauses(base, 6.0)


PRODUCT = ("app", "behaviours", "perception")


def _experiment_imports(tree: ast.AST, in_function: bool = False):
    """(line, module, whether inside a function) of every import of the experiments package."""
    for node in ast.iter_child_nodes(tree):
        inner = in_function or isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
        names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                 else [node.module or ""] if isinstance(node, ast.ImportFrom) and not node.level else [])
        for name in names:
            if name == "experiments" or name.startswith("experiments."):
                yield node.lineno, name, in_function
        yield from _experiment_imports(node, inner)


def test_the_product_does_not_import_the_experiments():
    """Nothing under app/, behaviours/ or perception/ imports experiments at module level; app/cli.py imports the
    experiment's command line inside functions only (building its parser, running the `experiment` command)."""
    root = Path(__file__).resolve().parents[1]
    found = []
    for path in sorted(p for d in PRODUCT for p in (root / d).rglob("*.py")):
        rel = path.relative_to(root).as_posix()
        for line, name, in_function in _experiment_imports(ast.parse(path.read_text(), rel)):
            assert in_function, f"{rel}:{line} imports {name} at module level"
            found.append((rel, name))
    assert found and {rel for rel, _ in found} == {"app/cli.py"}, found
    assert {name for _, name in found} == {"experiments.tmf.cli"}, found
