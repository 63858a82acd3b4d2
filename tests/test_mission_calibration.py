"""A calibration file from `target-tracker calibrate` replaces the rig's intrinsics in a mission run."""

from __future__ import annotations

import numpy as np
import pytest

from app.config import ConfigError, load_mission_config
from app.mission import run_mission
from perception.calibration.calibration_file import CalibrationFile, CameraCalibration, write_calibration
from sim_fixtures.scenario import load_scenario


class Cameras:
    """Observer that keeps each robot's tracking camera as the tree got it."""

    def start(self, scenario, runs, cameras):
        self.seen = {name: run.ctx.camera for name, run in runs.items()}
        self.right = {name: run.ctx.cameras.get("ir_right") for name, run in runs.items()}

    def tick(self, lines, bundles, runs):
        pass

    def close(self, report):
        pass


def _cal(width=640, height=480, fx=700.0) -> CameraCalibration:
    k = np.array([[fx, 0, width / 2 - 3], [0, fx + 1, height / 2 + 2], [0, 0, 1]], float)
    return CameraCalibration("cam", "pinhole", width, height, k, np.zeros(4))


def test_stereo_calibration_file_replaces_both_cameras_intrinsics(tmp_path):
    from perception.calibration.calibration_file import StereoExtrinsics

    path = tmp_path / "stereo.yaml"
    stereo = StereoExtrinsics(np.eye(3), np.array([-0.2, 0, 0]), np.eye(3), np.eye(3))
    write_calibration(path, CalibrationFile("stereo", {"left": _cal(fx=700.0), "right": _cal(fx=705.0)},
                                            stereo=stereo))
    scenario = load_scenario("tmf_two_robots")
    config = load_mission_config(None, {**scenario.mission, "robots": {
        **scenario.mission["robots"], "stereo_ir": {**scenario.mission["robots"]["stereo_ir"],
                                                    "calibration": str(path)}}})
    obs = Cameras()
    run_mission(scenario, config, max_ticks=2, observers=[obs])
    left, right = obs.seen["stereo_ir"], obs.right["stereo_ir"]
    assert (left.fx, left.fy, left.cx) == (700.0, 701.0, 317.0) and right.fx == 705.0
    assert left.mount_m != right.mount_m and left.modality == "thermal"  # the rig's mounts are kept
    assert obs.seen["omni_ir"].model == "omni"  # the other robot is untouched


def test_bad_calibration_is_refused_before_the_run(tmp_path):
    scenario = load_scenario("square")
    missing = load_mission_config(None, {**scenario.mission, "calibration": str(tmp_path / "nope.yaml")})
    with pytest.raises(ConfigError, match="nope.yaml"):
        run_mission(scenario, missing, max_ticks=1)
    path = tmp_path / "small.yaml"
    write_calibration(path, CalibrationFile("intrinsics", {"cam": _cal(320, 240)}))
    wrong = load_mission_config(None, {**scenario.mission, "calibration": str(path)})
    with pytest.raises(ConfigError, match="640x480, the calibration is for 320x240"):
        run_mission(scenario, wrong, max_ticks=1)
