"""The ``stereo_pair`` camera kind: a left and a right capture read together as one stereo camera. Two MJPG
videos made here through the plugin and a rig; Middlebury's Motorcycle pair (scikit-image) as two image
folders with ``depth = "stereo_sgbm"`` against its ground truth, through the same code path as stereo_sbs;
each rig problem named by its key; a side that cannot be opened; a failed read of one side a counted skip."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from app.cli import main
from app.rig import RigError, load_rig, rig_from_dict
from app.rig_source import RigSource
from app.sources.base import ReadFailed, SourceError
from app.sources.registry import create_source
from tests.test_rig_depth import RIG, _problems, assert_depth_matches_truth
from tests.test_sources import read_all, write_video
from tests.test_stereo_depth import BASELINE_MM, DOFFS_PX, F_PX, _calib_txt

DRIVE = {"sink": "null", "max_linear_mps": 0.3, "max_angular_rps": 0.8, "max_accel_mps2": 0.5}


def _pair_rig(source: list, **cam) -> dict:
    return {"name": "r", "rate_hz": 10, "drive": DRIVE,
            "cameras": [{"name": "eyes", "kind": "stereo_pair", "source": source, "hfov_deg": 90, **cam}]}


def test_two_videos_read_as_one_stereo_camera(tmp_path: Path) -> None:
    left = write_video(tmp_path / "left.avi", n=12)
    right = write_video(tmp_path / "right.avi", n=10, size=(64, 48))
    src = create_source("stereo_pair", camera="eyes", source=(str(left), str(right)), rate_hz=25.0)
    frames = read_all(src)
    src.close()
    assert len(frames) == 10  # the shorter side ends the pair
    assert [t for t, _ in frames[:3]] == [0.0, 0.1, 0.2]  # the left video's clock
    assert set(frames[0][1]) == {"eyes_left", "eyes_right"}
    assert frames[3][1]["eyes_left"].shape == (48, 64, 3)
    # frame k of each side together: both videos show k (grey 8 k, the digit k), so each pair matches
    assert all(np.abs(f["eyes_left"].astype(int) - f["eyes_right"]).mean() < 1.0 for _, f in frames)
    assert np.abs(frames[0][1]["eyes_left"].astype(int) - frames[5][1]["eyes_right"]).mean() > 20

    rig = rig_from_dict(_pair_rig(["left.avi", "right.avi"], names=["l", "r"]), "t.toml", tmp_path)
    assert rig.cameras[0].source == (str(left), str(right)) and rig.mission.camera == "l"
    rs = RigSource(rig)
    try:
        cams = rs.info.robots["r"].cameras
        assert set(cams) == {"l", "r"} and cams["l"].width == 64
        bundles = [rs.read() for _ in range(10)]
        assert rs.read() is None and rs.read_failures == {"eyes": 0}
    finally:
        rs.close()
    assert all(set(b["r"].images) == {"l", "r"} for b in bundles)


@pytest.fixture(scope="module")
def motorcycle(tmp_path_factory):
    skimage_data = pytest.importorskip("skimage.data")
    left_rgb, right_rgb, disp = skimage_data.stereo_motorcycle()
    d = tmp_path_factory.mktemp("pair")
    for side, img in (("left", left_rgb), ("right", right_rgb)):
        (d / side).mkdir()
        for k in range(2):
            cv2.imwrite(str(d / side / f"{k:03d}.png"), np.ascontiguousarray(img[:, :, ::-1]))
    h, w = left_rgb.shape[:2]
    (d / "calib.txt").write_text(_calib_txt(w, h))
    rig = RIG.replace('kind = "stereo_sbs"', 'kind = "stereo_pair"').replace(
        'source = "frames"', 'source = ["left", "right"]')
    (d / "rig.toml").write_text(rig)
    valid = np.isfinite(disp)
    truth_m = np.where(valid, F_PX * BASELINE_MM / 1000.0 / np.where(valid, disp + DOFFS_PX, 1.0), np.nan)
    return d, left_rgb, valid, truth_m


def test_motorcycle_pair_from_two_folders_with_depth(motorcycle, tmp_path: Path) -> None:
    d, left_rgb, valid, truth_m = motorcycle
    rig = load_rig(d / "rig.toml")
    assert rig.cameras[0].kind == "stereo_pair" and rig.mission.camera == "zed_left"
    src = RigSource(rig)
    try:
        info = src.info.robots["motorcycle"].cameras
        assert info["zed_left"].has_depth and not info["zed_right"].has_depth
        assert info["zed_right"].mount_m[1] == pytest.approx(-BASELINE_MM / 1000.0)
        bundles = [src.read() for _ in range(2)]
        assert src.read() is None
    finally:
        src.close()
    for b in bundles:
        assert_depth_matches_truth(b["motorcycle"].depth, left_rgb.shape[:2], valid, truth_m)
    report = tmp_path / "r.json"
    assert main(["run", "--rig", str(d / "rig.toml"), "--dry-run", "--max-ticks", "2", "--quiet",
                 "--report", str(report)]) == 0
    out = json.loads(report.read_text())
    assert out["ended"] == "completed" and out["ticks"] == 2


@pytest.mark.parametrize("source, extra, expected", [
    ("left.avi", {}, "cameras.eyes.source: a stereo_pair camera takes two sources, [left, right], got 'left.avi'"),
    (["left.avi"], {}, "cameras.eyes.source: a stereo_pair camera takes two sources"),
    (["left.avi", "gone.avi"], {}, "cameras.eyes.source[1]: nothing at "),
    (["left.avi", True], {}, "cameras.eyes.source[1]: expected a path, a glob or a device index, got True"),
    (["left.avi", "right.avi"], {"left_source": "x"}, "cameras.eyes.left_source: unknown key"),
    (["left.avi", "right.avi"], {"names": "lr"}, "cameras.eyes.names: expected tuple"),
])
def test_each_pair_problem_is_named(tmp_path: Path, source, extra, expected) -> None:
    write_video(tmp_path / "left.avi", n=3)
    write_video(tmp_path / "right.avi", n=3)
    with pytest.raises(RigError) as exc:
        rig_from_dict(_pair_rig(source, **extra), "t.toml", tmp_path)
    got = exc.value.problems
    assert len(got) == 1 and got[0].startswith(expected), got


def test_depth_on_a_pair_is_checked_like_sbs(motorcycle) -> None:
    d = motorcycle[0]
    cam = {"name": "zed", "kind": "stereo_pair", "source": [str(d / "left"), str(d / "right")],
           "calibration": str(d / "calib.txt"), "depth": "stereo_bm"}
    got = _problems({"name": "r", "rate_hz": 10, "cameras": [cam], "drive": DRIVE})
    assert got == ["cameras.zed.depth: unknown depth plugin 'stereo_bm' (did you mean 'stereo_sgbm'?)"]


def test_an_unopenable_side_and_a_failed_read_of_one_side(tmp_path: Path) -> None:
    left = write_video(tmp_path / "left.avi", n=3)
    (tmp_path / "right.avi").write_bytes(b"not a video at all")
    with pytest.raises(SourceError, match="camera 'eyes': cannot open '.*right.avi'"):
        create_source("stereo_pair", camera="eyes", source=(str(left), str(tmp_path / "right.avi")), rate_hz=10.0)
    with pytest.raises(SourceError, match="camera 'eyes': cannot open '/dev/video99'"):
        create_source("stereo_pair", camera="eyes", source=(str(left), "/dev/video99"), rate_hz=10.0)
    # images: right's second file cannot be decoded, a skipped and counted frame; the sides stay in step
    for side in ("l", "r"):
        (tmp_path / side).mkdir()
        for k in range(4):
            cv2.imwrite(str(tmp_path / side / f"{k}.png"), np.full((20, 30, 3), 40 * k, np.uint8))
    (tmp_path / "r" / "1.png").write_bytes(b"broken")
    src = create_source("stereo_pair", camera="eyes", source=(str(tmp_path / "l"), str(tmp_path / "r")), rate_hz=10.0)
    assert src.read() is not None
    with pytest.raises(ReadFailed, match="cannot decode"):
        src.read()
    t, images = src.read()
    assert t == pytest.approx(0.2) and int(images["eyes_left"][0, 0, 0]) == int(images["eyes_right"][0, 0, 0]) == 80
    src.close()
    rs = RigSource(rig_from_dict(_pair_rig(["l", "r"]), "t.toml", tmp_path))
    try:
        ticks = [rs.read() for _ in range(4)]
        assert rs.read() is None
    finally:
        rs.close()
    assert rs.read_failures == {"eyes": 1}
    pair = {"eyes_left", "eyes_right"}
    assert [set(b["r"].images) for b in ticks] == [pair, set(), pair, pair]
