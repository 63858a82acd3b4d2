"""The TMF experiment's realistic profile (experiments.tmf.realistic, issue 23): each error model on its own, and a
short realistic run held to its own figures. The long runs, whose figures the README quotes, are
``make experiment-tmf-realistic`` (``python -m experiments.tmf.checks realistic|sources``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from experiments.tmf import cli, realistic
from experiments.tmf import experiment as tmf
from sim_fixtures.scenario import load_scenario
from sim_fixtures.simulator import Simulator
from sim_fixtures.world import Body, HumanBodyModel, MaterialTable


@pytest.fixture(scope="module")
def scenario():
    return tmf.with_pauses(load_scenario("tmf_two_robots"), 1.0)


@pytest.fixture(scope="module")
def infos(scenario):
    inf = Simulator(scenario, render=False).camera_infos()
    return inf["stereo_ir"]["ir_left"], inf["stereo_ir"]["ir_right"], inf["omni_ir"]["omni"]


# -- configuration ------------------------------------------------------------------------------------------------
def test_bad_profiles_and_parameters_are_refused_naming_the_key():
    with pytest.raises(ValueError, match="TmfSettings.profile"):
        tmf.TmfSettings(profile="lab")
    with pytest.raises(ValueError, match="profile: unknown profile 'lab'"):
        tmf.profile_settings("lab")
    with pytest.raises(ValueError, match="PoseSurvey.xy_sd_m"):
        realistic.PoseSurvey(xy_sd_m=float("nan"))
    with pytest.raises(ValueError, match="TimeSkew.frame_rate_hz"):
        realistic.TimeSkew(frame_rate_hz=0.0)
    with pytest.raises(ValueError, match="LabCalibration.views"):
        realistic.LabCalibration(views=3)
    with pytest.raises(ValueError, match="ThermalOptics.fpn_k"):
        realistic.ThermalOptics(fpn_k=math.inf)
    with pytest.raises(ValueError, match="ThermalOptics.resolution"):
        realistic.ThermalOptics(resolution=(320,))
    with pytest.raises(ValueError, match="HumanBodyModel.sway_m"):
        HumanBodyModel(sway_m=float("nan"))
    with pytest.raises(ValueError, match="unknown error source 'lens'"):
        realistic.RealisticProfile().only("lens")
    with pytest.raises(ValueError, match="--sources: unknown error source 'lens'"):
        realistic.parse_sources("pose,lens")
    assert realistic.parse_sources("all") == realistic.SOURCES
    assert realistic.RealisticProfile().only("pose").active == ("pose",)


def test_scenario_tmf_table(scenario):
    assert realistic.scenario_profile(scenario) == "ideal"
    assert realistic.scenario_profile(dataclasses.replace(scenario, tmf={"profile": "realistic"})) == "realistic"
    with pytest.raises(ValueError, match=r"tmf.profile: unknown profile 'lab'"):
        realistic.scenario_profile(dataclasses.replace(scenario, tmf={"profile": "lab"}))
    with pytest.raises(ValueError, match=r"tmf.noise: unknown key"):
        realistic.scenario_profile(dataclasses.replace(scenario, tmf={"noise": 1}))


def test_scenario_file_refuses_a_bad_tmf_table():
    from sim_fixtures.scenario import ScenarioError, scenario_from_dict

    raw = load_scenario("tmf_two_robots").raw
    assert scenario_from_dict({**raw, "tmf": {"profile": "realistic"}}).tmf == {"profile": "realistic"}
    with pytest.raises(ScenarioError, match=r"tmf.profile: unknown profile 'lab'"):
        scenario_from_dict({**raw, "tmf": {"profile": "lab"}})
    with pytest.raises(ScenarioError, match=r"tmf.noise: unknown key"):
        scenario_from_dict({**raw, "tmf": {"noise": 1.0}})


def test_cli_refuses_bad_profile_options(capsys):
    assert cli.main(["--profile", "ideal", "--sources", "pose", "--max-ticks", "1", "--quiet"]) == 2
    assert "--sources needs --profile realistic" in capsys.readouterr().err
    assert cli.main(["--profile", "realistic", "--sources", "lens", "--max-ticks", "1", "--quiet"]) == 2
    assert "unknown error source 'lens'" in capsys.readouterr().err
    assert cli.main(["--pause-s", "nan", "--max-ticks", "1", "--quiet"]) == 2
    assert "--pause-s" in capsys.readouterr().err


def test_ideal_settings_are_the_default():
    assert tmf.profile_settings("ideal") == tmf.TmfSettings()


# -- calibration --------------------------------------------------------------------------------------------------
def test_lab_calibration_differs_from_the_truth_by_a_plausible_amount(infos):
    left, right, omni = infos
    rig = realistic.lab_calibration(7, realistic.LabCalibration(views=12), left, right, omni, 0.2)
    r = rig.report
    assert 0.05 < r["stereo_reprojection_px"] < 0.6  # heated boards: typically 0.2-0.5 px
    assert 0.05 < r["omni_reprojection_px"] < 0.6
    assert 0.0 < abs(r["baseline_err_mm"]) < 3.0
    assert 0.0 < r["stereo_rotation_err_deg"] < 0.5
    assert rig.left.fx != left.fx and abs(rig.left.fx / left.fx - 1.0) < 0.03
    assert (rig.omni.cx, rig.omni.cy, rig.omni.xi) != (omni.cx, omni.cy, omni.xi)
    # a point's bearing through the rectified image and the calibrated model: off the truth, but by < 0.5 degrees
    X = np.array([0.25, 0.1, 1.3])
    u, v = left.fx * X[0] / X[2] + left.cx, left.fy * X[1] / X[2] + left.cy
    mx, my = rig.maps[0]
    d = (mx - u) ** 2 + (my - v) ** 2
    iy, ix = np.unravel_index(np.argmin(d), d.shape)
    col = ix + (u - mx[iy, ix]) / (mx[iy, ix + 1] - mx[iy, ix])
    err = math.degrees(math.atan((col - rig.left.cx) / rig.left.fx) - math.atan(X[0] / X[2]))
    assert 0.0 < abs(err) < 0.5
    # the rectified images keep the image size
    a, b = rig.rectify(np.zeros((left.height, left.width), np.uint8), np.zeros((left.height, left.width), np.uint8))
    assert a.shape == b.shape == (left.height, left.width)


def test_tape_squares_move_the_board_and_none_keeps_a_printed_one():
    from perception.calibration.board import THESIS_BOARD
    from sim_fixtures.calibration_views import BoardHeat, board_temperature, tape_offsets

    assert tape_offsets(THESIS_BOARD, 0.0, 1) is None
    tape = tape_offsets(THESIS_BOARD, 0.0005, 1)
    assert tape.shape == (7, 9, 2) and 0.0002 < np.std(tape) < 0.001
    heat = BoardHeat(21.0, 28.0, 5.0, (0.1, 0.1), 0.0, 0.2, 0.003)
    plain, _ = board_temperature(THESIS_BOARD, heat)
    zero, _ = board_temperature(THESIS_BOARD, heat, np.zeros_like(tape))
    moved, _ = board_temperature(THESIS_BOARD, heat, tape)
    assert np.allclose(plain, zero, atol=1e-4)
    assert np.abs(moved - plain).max() > 0.1


# -- poses, time, optics -------------------------------------------------------------------------------------------
def test_surveyed_pose_is_off_the_truth_by_millimetres_and_tenths_of_a_degree():
    survey = realistic.PoseSurvey()
    pose = (1.0, 2.9, 0.0)
    assert realistic.surveyed_pose(31, 0, pose, None) == pose
    errs = np.array([np.subtract(realistic.surveyed_pose(s, 0, pose, survey), pose) for s in range(200)])
    assert realistic.surveyed_pose(31, 0, pose, survey) == realistic.surveyed_pose(31, 0, pose, survey)
    assert 0.004 < errs[:, :2].std() < 0.006
    assert 0.25 < math.degrees(errs[:, 2].std()) < 0.4
    assert realistic.surveyed_pose(31, 0, pose, survey) != realistic.surveyed_pose(31, 1, pose, survey)


def test_time_skew_is_tens_of_milliseconds_and_moves_a_walking_person(scenario):
    skew = realistic.TimeSkew()
    draws = np.array([realistic.time_skew_s(s, skew) for s in range(300)])
    assert realistic.time_skew_s(31, None) == 0.0
    assert 0.008 < np.abs(draws).mean() < 0.03 and np.abs(draws).max() < 0.08
    # the person walks from tick 12 (1 s pauses): the O-D robot's frame 50 ms later shows it moved, the stereo
    # robot's is the same, and the truth stays at the tick
    plain, late = Simulator(scenario), Simulator(scenario, time_offsets_s={"omni_ir": 0.05})
    a, b = plain.reset(), late.reset()
    for _ in range(14):
        a, b = plain.step(), late.step()
    assert a["omni_ir"].truth.actors["target"].speed > 0.4
    assert np.array_equal(a["stereo_ir"].images["ir_left"], b["stereo_ir"].images["ir_left"])
    assert not np.array_equal(a["omni_ir"].images["omni"], b["omni_ir"].images["omni"])
    assert a["omni_ir"].truth.actors["target"] == b["omni_ir"].truth.actors["target"]
    ring = [late.actors[0].prims(0.0), late.actors[0].prims(0.05)]
    moved = math.hypot(ring[1][0].x - ring[0][0].x, ring[1][0].y - ring[0][0].y)
    assert 0.015 < moved < 0.035  # 0.5 m/s for 50 ms
    with pytest.raises(KeyError, match="unknown robots"):
        Simulator(scenario, time_offsets_s={"nobody": 0.1})


def test_optics_add_a_fixed_pattern_and_no_blur_the_simulator_lacks():
    optics = realistic.ThermalOptics()
    assert optics.extra_blur_sigma_px == 0.0  # MTF 0.3 at Nyquist is 0.5 px; the simulator blurs by 1.1
    assert realistic.ThermalOptics(lens_mtf_nyquist=1e-4).extra_blur_sigma_px > 0.3  # the 1.1 px: MTF 0.003
    img = np.full((48, 64), 100, np.uint8)
    deg = realistic.Degrader(optics, img.shape, 31, 0)
    a, b = deg(img), deg(img)
    assert np.array_equal(a, b)  # a fixed pattern (the NETD is below the simulator's own noise)
    assert 0.2 < a.astype(float).std() < 0.8  # 50 mK + 20 mK of columns: ~0.45 grey levels
    mask = np.ones(img.shape, bool)
    mask[:5] = False
    assert (realistic.Degrader(optics, img.shape, 31, 2, mask)(img)[:5] == 0).all()


def test_checks_resolution_needs_the_optics_source():
    from experiments.tmf import checks

    s = checks.realistic_settings(("body", "optics"), (320, 240))
    assert s.realistic.optics.resolution == (320, 240) and s.realistic.active == ("body", "optics")
    with pytest.raises(ValueError, match="--resolution needs the optics source"):
        checks.realistic_settings(("body",), (320, 240))


def test_resolution_changes_the_thermal_cameras_only(scenario):
    prof = realistic.RealisticProfile(optics=realistic.ThermalOptics(resolution=(320, 240)))
    sc = realistic.realistic_scenario(scenario, prof)
    for r in sc.robots:
        for cam in r.cameras.values():
            assert (cam.width, cam.height) == (320, 240)
    assert realistic.realistic_scenario(scenario, realistic.RealisticProfile()) is scenario


# -- the body --------------------------------------------------------------------------------------------------
def _person(seed: int, table: MaterialTable | None = None) -> Body:
    return Body("human", 0, MaterialTable() if table is None else table, np.random.default_rng(1), 21.0,
                model=HumanBodyModel(), model_rng=np.random.default_rng([seed, 2323]))


def test_the_realistic_body_is_not_two_cylinders():
    table = MaterialTable()
    body = _person(3, table)
    prims = body.prims(2.0, 3.0, 0.0)
    by = {p.obj: p for p in prims}
    leg = [by[body.ids[f"{seg}_l"]] for seg in ("thigh_hi", "thigh_lo", "shin_hi", "shin_lo")]
    radii = [p.a for p in leg]
    assert radii[0] > radii[1] > radii[3] and radii[2] > radii[3]  # tapered
    assert leg[3].x < leg[0].x - 0.01  # bent: the shin leans back from the knee (facing +x)
    temps = {m.temperature_c for m in table.materials}
    assert len(temps) >= 6 and max(temps) - min(temps) > 5.0  # warm skin, cool clothes and shoes
    kinds = [(_person(s).coat, _person(s).bag) for s in range(40)]
    assert 8 < sum(c for c, _ in kinds) < 32 and 8 < sum(b for _, b in kinds) < 32
    # quiet stance sways it by millimetres off its floor mark
    xs = [by_time.x for by_time in (body.prims(2.0, 3.0, 0.0, t=t)[0] for t in np.linspace(0, 5, 26))]
    assert 0.002 < np.ptp(xs) < 0.03
    # and the plain person is the old one
    plain = Body("human", 0, MaterialTable(), np.random.default_rng(1), 21.0)
    assert [p.kind for p in plain.prims(2.0, 3.0, 0.0)] == ["cyl", "cyl", "box", "cyl", "cyl", "cyl", "sphere"]


# -- a short realistic run -------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def short_run() -> dict:
    settings = dataclasses.replace(tmf.profile_settings("realistic"), pause_s=1.0)
    return tmf.run_experiment(max_ticks=N_SHORT, progress=False, settings=settings)


N_SHORT = 50  # 1 s pauses: long range on ticks 0-10, medium 18-28, close 39-49
# the scenario as written (seed 31), realistic, 1 s pauses, 50 ticks: its own figures (mm), 20 s
SHORT_MM = {
    "close": {"stereo": 9.689, "stereo_features": 5.858, "od_fusion": 16.726, "average": 10.955, "map": 11.5},
    "medium": {"stereo": 3.454, "stereo_features": 18.951, "od_fusion": 20.159, "average": 11.422, "map": 13.076},
    "long": {"stereo": 3.66, "stereo_features": 29.975, "od_fusion": 24.593, "average": 10.552, "map": 17.683},
}


def test_short_realistic_run(short_run):
    out = short_run
    assert out["profile"]["name"] == "realistic"
    assert out["profile"]["sources"] == list(realistic.SOURCES)
    assert 0.05 < out["profile"]["calibration"]["stereo_reprojection_px"] < 0.6
    for name in ("close", "medium", "long"):
        e = out["ranges"][name]
        assert e["n"] >= 8
        for m in ("stereo", "od_fusion", "map"):
            assert math.isfinite(e[f"{m}_mm"]) and math.isfinite(e[f"{m}_nees"])
        assert e["map_mm"] <= max(e["stereo_mm"], e["od_fusion_mm"]) + 1e-9
        # the realistic errors are millimetres to tens of millimetres, not the ideal's hundredths
        assert 1.0 < max(e["stereo_mm"], e["od_fusion_mm"]) < 200.0


def test_short_realistic_run_figures(short_run):
    """One stance is not the goals' test (that is ``checks realistic`` over 24): this pins what the profile gives."""
    for name, want in SHORT_MM.items():
        got = short_run["ranges"][name]
        for method, mm in want.items():
            assert got[f"{method}_mm"] == pytest.approx(mm, rel=0.05, abs=0.05), (name, method, got[f"{method}_mm"])
    assert short_run["profile"]["time_skew_ms"] == pytest.approx(8.105, abs=1e-3)
