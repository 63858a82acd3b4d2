"""Camera source plugins (app/sources) on files made here: video, images, side-by-side stereo, the Y16
conversion, sources that cannot be opened, a read that hangs, and a video truncated mid-run."""

from __future__ import annotations

import re
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from app.rig import rig_from_dict
from app.rig_source import CommandOdometry, RigSource
from app.sources.base import ReadFailed, SourceError, TimedReader
from app.sources.registry import SOURCES, create_source
from app.sources.stereo_sbs import split_sbs
from app.sources.thermal_y16 import as_y16, celsius_from_centikelvin, grey_from_celsius


def write_video(path: Path, n: int = 30, size: tuple[int, int] = (64, 48), fps: float = 10.0) -> Path:
    w = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), fps, size)
    for k in range(n):
        img = np.full((size[1], size[0], 3), 8 * k, np.uint8)
        cv2.putText(img, str(k), (5, 30), cv2.FONT_HERSHEY_SIMPLEX, 1, (255, 255, 255))
        w.write(img)
    w.release()
    return path


def read_all(src) -> list:
    out = []
    while (got := src.read()) is not None:
        out.append(got)
    return out


def test_registry_names_every_kind() -> None:
    assert set(SOURCES) == {"video", "images", "stereo_sbs", "stereo_pair", "thermal_y16", "rgbd", "ros2_image"}


def test_video_file_frames_timed_by_its_fps(tmp_path: Path) -> None:
    src = create_source("video", camera="left", source=str(write_video(tmp_path / "v.avi")), rate_hz=25.0)
    frames = read_all(src)
    src.close()
    assert len(frames) == 30
    assert [t for t, _ in frames[:3]] == [0.0, 0.1, 0.2]
    assert frames[0][1]["left"].shape == (48, 64, 3) and frames[0][1]["left"].dtype == np.uint8


def test_images_folder_and_glob_sorted_by_name(tmp_path: Path) -> None:
    for k in (2, 0, 1):
        cv2.imwrite(str(tmp_path / f"f{k:03d}.png"), np.full((20, 30, 3), 50 * k, np.uint8))
    (tmp_path / "notes.txt").write_text("not an image")
    for source in (str(tmp_path), str(tmp_path / "f*.png")):
        src = create_source("images", camera="cam", source=source, rate_hz=5.0)
        frames = read_all(src)
        assert [t for t, _ in frames] == [0.0, 0.2, 0.4]
        assert [int(im["cam"][0, 0, 0]) for _, im in frames] == [0, 50, 100]


def test_images_undecodable_file_is_a_failed_read(tmp_path: Path) -> None:
    cv2.imwrite(str(tmp_path / "a.png"), np.zeros((4, 4, 3), np.uint8))
    (tmp_path / "b.png").write_bytes(b"not a png")
    src = create_source("images", camera="cam", source=str(tmp_path), rate_hz=5.0)
    src.read()
    with pytest.raises(ReadFailed, match="cannot decode"):
        src.read()
    assert src.read() is None


def test_stereo_sbs_splits_halves_and_names_them(tmp_path: Path) -> None:
    frame = np.zeros((10, 40, 3), np.uint8)
    frame[:, 20:] = 200
    cv2.imwrite(str(tmp_path / "sbs.png"), frame)
    src = create_source("stereo_sbs", camera="zed", source=str(tmp_path / "sbs.png"), rate_hz=10.0)
    _, images = src.read()
    assert set(images) == {"zed_left", "zed_right"}
    assert images["zed_left"].shape == (10, 20, 3) and images["zed_left"].max() == 0
    assert images["zed_right"].min() == 200
    named = create_source("stereo_sbs", camera="zed", source=str(tmp_path), rate_hz=10.0, names=("left", "right"))
    assert set(named.read()[1]) == {"left", "right"}
    with pytest.raises(ValueError, match="even width"):
        split_sbs(np.zeros((4, 5), np.uint8))


def test_y16_centikelvin_to_celsius_and_grey() -> None:
    raw = np.array([[27315, 29315, 30315], [31315, 0, 65535]], np.uint16)  # 0, 20, 30, 40 degC, ...
    temp = celsius_from_centikelvin(raw)
    assert temp.dtype == np.float32
    np.testing.assert_allclose(temp[0], [0.0, 20.0, 30.0], atol=1e-3)
    grey = grey_from_celsius(temp, (20.0, 40.0))
    assert grey.dtype == np.uint8
    assert grey.tolist() == [[0, 0, 128], [255, 0, 255]]
    assert grey_from_celsius(np.array([np.nan]), (20.0, 40.0)).tolist() == [0]
    with pytest.raises(ValueError, match="rise"):
        grey_from_celsius(temp, (40.0, 20.0))
    # a backend that hands the frame over as raw bytes
    assert np.array_equal(as_y16(raw.view(np.uint8).reshape(1, -1), 3, 2), raw)


@pytest.mark.parametrize("kind,source", [("video", "missing.avi"), ("images", "nothing/*.png"),
                                         ("video", "/dev/video99"), ("thermal_y16", "/dev/video99"),
                                         ("stereo_sbs", "missing.mp4")])
def test_unopenable_source_names_camera_and_source(tmp_path: Path, kind: str, source: str) -> None:
    src = source if source.startswith("/dev") else str(tmp_path / source)
    with pytest.raises(SourceError, match=re.escape(f"camera 'cam1': cannot open '{src}'")):
        create_source(kind, camera="cam1", source=src, rate_hz=10.0)


def test_timed_reader_never_hangs() -> None:
    gate = threading.Event()

    def stuck() -> int:
        gate.wait(5.0)
        return 7

    read = TimedReader(stuck, 0.05, "camera 'c'")
    t0 = time.perf_counter()
    with pytest.raises(ReadFailed, match="no frame within 0.05 s"):
        read()
    assert time.perf_counter() - t0 < 1.0
    gate.set()
    assert read() == 7  # the same read, not a second one
    read.close()


def _video_rig(path: Path, max_failures: int = 4) -> dict:
    return {"name": "r", "rate_hz": 10,
            "cameras": [{"name": "left", "kind": "video", "source": str(path), "hfov_deg": 60,
                         "max_failures": max_failures}],
            "drive": {"sink": "null", "max_linear_mps": 0.3, "max_angular_rps": 0.8, "max_accel_mps2": 0.5}}


def test_rig_source_bundles(tmp_path: Path) -> None:
    rig = rig_from_dict(_video_rig(write_video(tmp_path / "v.avi", n=5)))
    src = RigSource(rig, CommandOdometry())
    info = src.info
    assert info.name == "r" and list(info.robots) == ["r"] and not info.has_truth and info.n_ticks is None
    cam = info.robots["r"].cameras["left"]
    assert (cam.width, cam.height, cam.model) == (64, 48, "pinhole") and cam.cx == 31.5
    bundles = read_all(src)
    src.close()
    assert len(bundles) == 5
    b = bundles[1]["r"]
    assert b.t == pytest.approx(0.1) and b.tick == 1 and b.depth is None and b.marker is None
    assert set(b.images) == {"left"} and b.odometry.x == 0.0


def test_truncated_video_skips_counted_then_ends(tmp_path: Path) -> None:
    whole = write_video(tmp_path / "v.avi", n=30)
    cut = tmp_path / "cut.avi"
    data = whole.read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    src = RigSource(rig_from_dict(_video_rig(cut, max_failures=4)))
    bundles = read_all(src)
    src.close()
    good = [b for b in bundles if "left" in b["r"].images]
    assert 5 < len(good) < 30
    assert len(bundles) - len(good) == 3  # skipped ticks, then the fourth failure in a row ends it
    assert src.read_failures == {"left": 4} and "4 failed reads in a row" in src.ended
    ts = [b["r"].t for b in bundles]
    assert ts == sorted(ts)  # skipped ticks keep the clock moving


def test_command_odometry_integrates_commands() -> None:
    odo = CommandOdometry()
    odo.advance(0.0)
    odo.set_command((0.5, 0.0, 0.0))
    o = odo.advance(2.0)
    assert (o.x, o.y, o.vx) == pytest.approx((1.0, 0.0, 0.5))
    odo.set_command((0.0, 0.0, np.pi / 2))
    assert odo.advance(3.0).theta == pytest.approx(np.pi / 2)
    odo.set_command((1.0, 0.0, 0.0))
    o = odo.advance(4.0)
    assert (o.x, o.y) == pytest.approx((1.0, 1.0))
