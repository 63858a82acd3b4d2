"""Fixture streams: record synthetic FrameBundles, replay them bit for bit, and refuse damaged recordings clearly."""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from perception.frames import (
    ActorTruth,
    BoxTruth,
    CameraInfo,
    FrameBundle,
    ImuSample,
    MarkerPose,
    Odometry,
    Truth,
    quantise_depth_m,
)
from sim_fixtures.recording import (
    FORMAT,
    VERSION,
    Recorder,
    RecordingError,
    ReplaySource,
    open_stream,
    summarise,
)

W, H = 64, 48
DT = 1.0 / 30.0
SCENARIO = {"name": "unit", "seed": 7, "dt_s": DT, "duration_s": 0.1 + 0.2, "world": {"size_m": [8.0, 6.5]},
            "robots": [{"name": "tracker", "sensor": "stereo"}, {"name": "scout", "sensor": "omni_ir"}]}


def _cams(w: int = W, h: int = H) -> dict[str, dict[str, CameraInfo]]:
    f = 0.9 * w
    return {
        "tracker": {
            "left": CameraInfo("left", "pinhole", w, h, f, f, w / 2 - 0.5, h / 2 - 0.5, mount_m=(0.12, 0.03, 0.4),
                               has_depth=True),
            "right": CameraInfo("right", "pinhole", w, h, f, f, w / 2 - 0.5, h / 2 - 0.5, mount_m=(0.12, -0.03, 0.4)),
        },
        "scout": {
            "ir_left": CameraInfo("ir_left", "pinhole", w, h, f, f, w / 2, h / 2, mount_m=(0.1, 0.05, 0.3),
                                  modality="thermal"),
            "ir_right": CameraInfo("ir_right", "pinhole", w, h, f, f, w / 2, h / 2, mount_m=(0.1, -0.05, 0.3),
                                   modality="thermal"),
            "omni": CameraInfo("omni", "omni", w, h, 0.31 * w, 0.31 * w, w / 2, h / 2, xi=0.87, yaw_rad=-1.2345678901,
                               modality="thermal"),
        },
    }


def _depth(rng: np.random.Generator, w: int, h: int) -> np.ndarray:
    d = rng.uniform(0.2, 12.0, size=(h, w)).astype(np.float32)
    d[rng.random((h, w)) < 0.15] = np.nan
    d[0, :3] = [0.0, -1.0, 80.0]  # invalid values that quantise to NaN
    return quantise_depth_m(d)


def _truth(rng: np.random.Generator, tick: int) -> Truth:
    fl = lambda: float(rng.normal())  # noqa: E731
    return Truth(
        robot_pose=(fl(), fl(), fl()),
        actors={"target": ActorTruth("robot", fl(), fl(), fl(), abs(fl())),
                "alice": ActorTruth("human", fl(), fl(), fl(), abs(fl()))},
        boxes={
            "left": [BoxTruth("target", "robot", (10.25, 3.5, 20.125, 14.0), (9.0, 3.0, 22.0, 15.5), 0.873451, False),
                     BoxTruth("alice", "human", None, (0.0, 1.0, 5.0, 30.0), 0.0, True)],
            "right": [],
        },
        collisions=("wall", "obstacle:box0") if tick % 2 else (),
    )


def _bundles(rng: np.random.Generator, tick: int, w: int = W, h: int = H) -> dict[str, FrameBundle]:
    fl = lambda: float(rng.normal())  # noqa: E731
    t = tick * DT
    tracker = FrameBundle(
        t=t, tick=tick, robot="tracker",
        images={"left": rng.integers(0, 256, (h, w, 3), dtype=np.uint8),
                "right": rng.integers(0, 256, (h, w, 3), dtype=np.uint8)},
        depth=_depth(rng, w, h),
        odometry=Odometry(fl(), fl(), fl(), fl(), fl(), fl(), (fl(), fl(), fl())),
        imu=ImuSample(fl(), fl(), 1e-300 * fl()),
        marker=MarkerPose(fl(), fl(), fl()) if tick % 2 == 0 else None,
        truth=_truth(rng, tick),
        extras={"note": f"tick {tick}", "gain": 0.1 + 0.2, "flags": [1, 2, 3], "nested": {"a": None}},
    )
    scout = FrameBundle(
        t=t, tick=tick, robot="scout",
        images={"ir_left": rng.integers(0, 256, (h, w), dtype=np.uint8),
                "ir_right": rng.integers(0, 256, (h, w), dtype=np.uint8),
                "omni": rng.integers(0, 256, (h, w), dtype=np.uint8)},
        depth=None,
        odometry=Odometry(fl(), fl(), fl(), fl(), fl(), fl()),
        imu=ImuSample(fl(), fl(), fl()),
        marker=None,
        truth=None,
    )
    return {"tracker": tracker, "scout": scout}


def _make_ticks(n: int = 5, seed: int = 1234, w: int = W, h: int = H) -> list[dict[str, FrameBundle]]:
    rng = np.random.default_rng(seed)
    return [_bundles(rng, k, w, h) for k in range(n)]


def _record(out: Path, ticks: list[dict[str, FrameBundle]], close: bool = True, **kw) -> Path:
    h, w = next(iter(next(iter(ticks[0].values())).images.values())).shape[:2] if ticks else (H, W)
    rec = Recorder(out, SCENARIO, _cams(w, h), DT, **kw)
    for b in ticks:
        rec.write(b)
    if close:
        rec.close()
    return out


def _assert_bundle_equal(got: FrameBundle, want: FrameBundle, rgb_exact: bool = True) -> None:
    assert got.t == want.t and got.tick == want.tick and got.robot == want.robot
    assert got.odometry == want.odometry
    assert got.imu == want.imu
    assert got.marker == want.marker
    assert got.truth == want.truth
    assert got.extras == want.extras
    assert got.meta() == want.meta()
    assert set(got.images) == set(want.images)
    for cam, img in want.images.items():
        g = got.images[cam]
        assert g.dtype == img.dtype and g.shape == img.shape, cam
        if rgb_exact or img.ndim == 2:
            assert np.array_equal(g, img), cam
    if want.depth is None:
        assert got.depth is None
    else:
        assert got.depth is not None
        assert got.depth.dtype == np.float32 and got.depth.shape == want.depth.shape
        assert np.array_equal(np.isnan(got.depth), np.isnan(want.depth))
        assert np.array_equal(got.depth, want.depth, equal_nan=True)


def _assert_ticks_equal(got: list[dict[str, FrameBundle]], want: list[dict[str, FrameBundle]], **kw) -> None:
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        assert list(g) == list(w)
        for robot in w:
            _assert_bundle_equal(g[robot], w[robot], **kw)


@pytest.fixture(scope="module")
def ticks() -> list[dict[str, FrameBundle]]:
    return _make_ticks()


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory, ticks) -> Path:
    return _record(tmp_path_factory.mktemp("rec") / "good", ticks)


@pytest.fixture
def damaged(tmp_path: Path, recording: Path) -> Path:
    """A private copy of the good recording, free to be broken."""
    dst = tmp_path / "damaged"
    shutil.copytree(recording, dst)
    return dst


def _index(rec: Path) -> list[dict]:
    return [json.loads(line) for line in (rec / "frames.jsonl").read_text().splitlines()]


def _file(rec: Path, tick: int, robot: str, cam: str) -> Path:
    entry = _index(rec)[tick]["robots"][robot]
    return rec / (entry["depth"] if cam == "depth" else entry["files"][cam])["path"]


# -- round trip --------------------------------------------------------------------------------------------------


def test_round_trip_is_exact(recording: Path, ticks) -> None:
    src = ReplaySource(recording)
    assert len(src) == 5
    got = list(src)
    _assert_ticks_equal(got, ticks)
    assert src.errors == []
    assert got[1]["tracker"].truth.collision and not got[0]["tracker"].truth.collision
    assert got[0]["tracker"].truth.boxes["left"][1].box is None
    # iterating again gives the same again
    _assert_ticks_equal(list(src), ticks)


def test_manifest_contents(recording: Path) -> None:
    src = open_stream(recording)
    m = src.manifest
    assert m["format"] == FORMAT and m["version"] == VERSION == 1
    assert m["complete"] is True and m["n_ticks"] == 5
    assert m["rgb_format"] == "png" and m["created_by"]
    assert src.robots == ["tracker", "scout"]
    assert src.cameras == _cams()
    assert src.dt_s == DT  # exact float
    assert src.scenario_raw == SCENARIO
    assert open_stream(recording / "manifest.json").robots == src.robots


def test_layout_on_disk(recording: Path) -> None:
    assert sorted(p.name for p in recording.iterdir()) == ["frames", "frames.jsonl", "manifest.json"]
    assert sorted(p.name for p in (recording / "frames").iterdir()) == [f"{k:06d}" for k in range(5)]
    names = sorted(p.name for p in (recording / "frames" / "000003").iterdir())
    assert names == ["scout_ir_left.png", "scout_ir_right.png", "scout_omni.png",
                     "tracker_depth.png", "tracker_left.png", "tracker_right.png"]
    lines = _index(recording)
    assert [r["tick"] for r in lines] == list(range(5))
    t3 = lines[3]["robots"]["tracker"]
    assert t3["files"]["left"]["path"] == "frames/000003/tracker_left.png"
    assert t3["files"]["left"]["bytes"] == (recording / t3["files"]["left"]["path"]).stat().st_size
    assert lines[3]["robots"]["scout"]["depth"] is None
    depth = cv2.imread(str(recording / t3["depth"]["path"]), cv2.IMREAD_UNCHANGED)
    assert depth.dtype == np.uint16 and depth.shape == (H, W)
    assert depth[0, 0] == 0 and depth[0, 1] == 0 and depth[0, 2] == 0  # invalid -> 0


def test_round_trip_vga(tmp_path: Path) -> None:
    ticks = _make_ticks(n=2, seed=99, w=640, h=480)
    rec = _record(tmp_path / "vga", ticks)
    _assert_ticks_equal(list(ReplaySource(rec)), ticks)


def test_jpeg_rgb_is_close_and_others_exact(tmp_path: Path) -> None:
    ticks = _make_ticks()
    rng = np.random.default_rng(5)
    # smooth RGB so that the JPEG error is small and meaningful to bound
    yy, xx = np.mgrid[0:H, 0:W]
    for b in ticks:
        for cam in ("left", "right"):
            base = ((xx * 3 + yy * 2) % 256).astype(np.uint8)
            b["tracker"].images[cam] = np.dstack([base, base[::-1], np.full_like(base, rng.integers(0, 256))])
    rec = _record(tmp_path / "jpeg", ticks, rgb_format="jpeg", jpeg_quality=90)
    assert ReplaySource(rec).manifest["rgb_format"] == "jpeg"
    got = list(ReplaySource(rec))
    _assert_ticks_equal(got, ticks, rgb_exact=False)  # meta, thermal and depth still exact
    for g, w in zip(got, ticks, strict=True):
        diff = np.abs(g["tracker"].images["left"].astype(int) - w["tracker"].images["left"].astype(int))
        assert diff.mean() < 4.0
    left = _file(rec, 2, "tracker", "left")
    assert left.suffix == ".jpg"
    assert _file(rec, 2, "scout", "omni").suffix == ".png"
    assert _file(rec, 2, "tracker", "depth").suffix == ".png"
    # the file CRC is still checked for JPEG
    data = bytearray(left.read_bytes())
    data[len(data) // 2] ^= 0x01
    left.write_bytes(bytes(data))
    with pytest.raises(RecordingError, match=r"tick 2 \(robot 'tracker', camera 'left'\).*CRC32"):
        list(ReplaySource(rec))


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(vals=st.lists(st.floats(allow_nan=False, allow_infinity=True, width=64), min_size=10, max_size=10),
       t=st.floats(min_value=0.0, max_value=1e9, allow_nan=False))
def test_meta_floats_round_trip_exactly(vals: list[float], t: float) -> None:
    img = np.zeros((6, 8, 3), np.uint8)
    b = FrameBundle(t=t, tick=0, robot="tracker", images={"left": img}, depth=None,
                    odometry=Odometry(*vals[:6], wheel_speeds=(vals[6], vals[7], vals[8])),
                    imu=ImuSample(vals[9], vals[0], vals[1]), marker=MarkerPose(vals[2], vals[3], vals[4]))
    cams = {"tracker": {"left": CameraInfo("left", "pinhole", 8, 6, vals[5], 1.0, 4.0, 3.0)}}
    with tempfile.TemporaryDirectory() as d:
        with Recorder(Path(d) / "r", {"x": vals[0]}, cams, dt_s=t) as rec:
            rec.write({"tracker": b})
        src = ReplaySource(Path(d) / "r")
        (got,) = list(src)
        assert got["tracker"].meta() == b.meta()
        assert src.cameras == cams and src.dt_s == t and src.scenario_raw == {"x": vals[0]}


def test_numpy_scalars_in_meta_are_stored_as_values(tmp_path: Path) -> None:
    b = _make_ticks(1)[0]
    b["scout"].extras = {"score": np.float32(0.75), "count": np.int64(3), "ok": np.bool_(True)}
    rec = _record(tmp_path / "np", [b])
    (got,) = list(ReplaySource(rec))
    assert got["scout"].extras == {"score": 0.75, "count": 3, "ok": True}


# -- crashes -----------------------------------------------------------------------------------------------------


def test_crash_leaves_incomplete_but_replayable_prefix(tmp_path: Path, ticks) -> None:
    rec = _record(tmp_path / "crash", ticks[:3], close=False)
    m = json.loads((rec / "manifest.json").read_text())
    assert m["complete"] is False and m["n_ticks"] is None
    src = ReplaySource(rec)
    assert not src.complete and len(src) == 3
    _assert_ticks_equal(list(src), ticks[:3])
    s = summarise(rec)
    assert s["complete"] is False and s["ticks"] == 3


def test_crash_mid_tick_files_without_index_line(tmp_path: Path, ticks) -> None:
    rec = _record(tmp_path / "crash", ticks[:4], close=False)
    # the crash hit after tick 4's files but before its index line: simulate with stray files
    (rec / "frames" / "000004").mkdir()
    (rec / "frames" / "000004" / "tracker_left.png").write_bytes(b"\x89PNG half")
    _assert_ticks_equal(list(ReplaySource(rec)), ticks[:4])


def test_context_manager_marks_complete_and_exception_incomplete(tmp_path: Path, ticks) -> None:
    with Recorder(tmp_path / "ok", SCENARIO, _cams(), DT) as rec:
        for b in ticks[:2]:
            rec.write(b)
    assert ReplaySource(tmp_path / "ok").manifest["complete"] is True
    with pytest.raises(KeyboardInterrupt), Recorder(tmp_path / "ko", SCENARIO, _cams(), DT) as rec:
        rec.write(ticks[0])
        raise KeyboardInterrupt
    src = ReplaySource(tmp_path / "ko")
    assert src.manifest["complete"] is False and src.manifest["n_ticks"] == 1
    assert "KeyboardInterrupt" in src.manifest["error"]
    _assert_ticks_equal(list(src), ticks[:1])


# -- damage ------------------------------------------------------------------------------------------------------


def _check_damage(rec: Path, ticks, broken_tick: int, pattern: str) -> RecordingError:
    """Strict: raises at the broken tick after yielding the good prefix; non-strict: stops there and records it."""
    yielded: list[dict[str, FrameBundle]] = []
    with pytest.raises(RecordingError, match=pattern) as ei:
        for b in ReplaySource(rec, strict=True):
            yielded.append(b)
    _assert_ticks_equal(yielded, ticks[:broken_tick])
    assert ei.value.tick == broken_tick
    assert str(rec) in str(ei.value)
    assert f"tick {broken_tick}" in str(ei.value)

    src = ReplaySource(rec, strict=False)
    got = list(src)
    _assert_ticks_equal(got, ticks[:broken_tick])
    assert len(src.errors) == 1
    err = src.errors[0]
    assert err.tick == broken_tick and str(err) == str(ei.value)
    return err


def test_truncated_image(damaged: Path, ticks) -> None:
    f = _file(damaged, 3, "tracker", "left")
    full = f.read_bytes()
    f.write_bytes(full[: len(full) // 3])
    err = _check_damage(damaged, ticks, 3, r"tick 3 \(robot 'tracker', camera 'left'\): "
                        r"frames/000003/tracker_left\.png is truncated")
    assert f"is truncated ({len(full) // 3} of {len(full)} bytes)" in str(err)
    assert err.path == f and err.robot == "tracker" and err.camera == "left"


def test_flipped_byte_in_png(damaged: Path, ticks) -> None:
    f = _file(damaged, 2, "scout", "omni")
    data = bytearray(f.read_bytes())
    data[len(data) // 2] ^= 0x40
    f.write_bytes(bytes(data))
    err = _check_damage(damaged, ticks, 2, r"tick 2 \(robot 'scout', camera 'omni'\): "
                        r"frames/000002/scout_omni\.png fails its CRC32 check")
    assert err.path == f


def test_flipped_byte_in_depth(damaged: Path, ticks) -> None:
    f = _file(damaged, 1, "tracker", "depth")
    data = bytearray(f.read_bytes())
    data[-20] ^= 0xFF
    f.write_bytes(bytes(data))
    _check_damage(damaged, ticks, 1, r"tick 1 \(robot 'tracker', camera 'depth'\): "
                  r"frames/000001/tracker_depth\.png fails its CRC32")


def test_missing_image(damaged: Path, ticks) -> None:
    f = _file(damaged, 3, "scout", "ir_right")
    f.unlink()
    err = _check_damage(damaged, ticks, 3, r"frames/000003/scout_ir_right\.png is missing")
    assert err.path == f


def test_oversized_image(damaged: Path, ticks) -> None:
    f = _file(damaged, 0, "tracker", "right")
    f.write_bytes(f.read_bytes() + b"junk")
    _check_damage(damaged, ticks, 0, r"tracker_right\.png has the wrong size")


def test_undecodable_image_with_matching_crc(damaged: Path, ticks) -> None:
    import zlib

    f = _file(damaged, 4, "tracker", "left")
    garbage = b"this is not an image at all" * 10
    f.write_bytes(garbage)
    lines = (damaged / "frames.jsonl").read_text().splitlines()
    rec = json.loads(lines[4])
    rec["robots"]["tracker"]["files"]["left"].update(crc32=zlib.crc32(garbage), bytes=len(garbage))
    lines[4] = json.dumps(rec)
    (damaged / "frames.jsonl").write_text("\n".join(lines) + "\n")
    _check_damage(damaged, ticks, 4, r"tick 4 \(robot 'tracker', camera 'left'\): "
                  r"frames/000004/tracker_left\.png could not be decoded")


def test_truncated_last_index_line(damaged: Path, ticks) -> None:
    idx = damaged / "frames.jsonl"
    text = idx.read_bytes()
    last_start = text.rstrip(b"\n").rfind(b"\n") + 1
    idx.write_bytes(text[: last_start + (len(text) - last_start) // 2])
    src = ReplaySource(damaged)
    assert len(src) == 4
    err = _check_damage(damaged, ticks, 4, r"tick 4: frames\.jsonl line 5 is truncated")
    assert err.path == idx


def test_complete_recording_missing_index_lines(damaged: Path, ticks) -> None:
    idx = damaged / "frames.jsonl"
    idx.write_text("".join(idx.read_text().splitlines(keepends=True)[:3]))
    _check_damage(damaged, ticks, 3, r"frames\.jsonl lists 3 ticks but manifest\.json says .* has 5")


def test_garbage_index_line_in_the_middle(damaged: Path, ticks) -> None:
    idx = damaged / "frames.jsonl"
    lines = idx.read_text().splitlines(keepends=True)
    lines[2] = "{not json\n"
    idx.write_text("".join(lines))
    _check_damage(damaged, ticks, 2, r"tick 2: frames\.jsonl line 3 cannot be parsed")


def _write_manifest(rec: Path, **changes) -> None:
    p = rec / "manifest.json"
    m = json.loads(p.read_text())
    m.update(changes)
    p.write_text(json.dumps(m))


def test_unsupported_version_refused_at_once(damaged: Path) -> None:
    _write_manifest(damaged, version=99)
    with pytest.raises(RecordingError, match=r"manifest\.json has unsupported version 99 .*supports version 1") as ei:
        ReplaySource(damaged)
    assert ei.value.tick is None and ei.value.path == damaged / "manifest.json"
    assert str(damaged) in str(ei.value)


def test_wrong_format_refused_at_once(damaged: Path) -> None:
    _write_manifest(damaged, format="some-other-thing")
    with pytest.raises(RecordingError, match=r"format 'some-other-thing', not a 'target-tracker-fixture'"):
        ReplaySource(damaged)


def test_missing_or_broken_manifest_or_directory(tmp_path: Path, damaged: Path) -> None:
    with pytest.raises(RecordingError, match="no such directory"):
        ReplaySource(tmp_path / "nope")
    (damaged / "manifest.json").write_text('{"format": "target-tracker-fixture", "vers')
    with pytest.raises(RecordingError, match=r"manifest\.json cannot be parsed"):
        ReplaySource(damaged)
    (damaged / "manifest.json").unlink()
    with pytest.raises(RecordingError, match=r"manifest\.json is missing"):
        summarise(damaged)


def test_missing_index_refused(damaged: Path) -> None:
    (damaged / "frames.jsonl").unlink()
    with pytest.raises(RecordingError, match=r"frames\.jsonl is missing"):
        ReplaySource(damaged)


# -- recorder refusals and summary -------------------------------------------------------------------------------


def test_recorder_refusals(tmp_path: Path, recording: Path, ticks) -> None:
    with pytest.raises(FileExistsError):
        Recorder(recording, SCENARIO, _cams(), DT)
    with pytest.raises(ValueError, match="rgb_format"):
        Recorder(tmp_path / "a", SCENARIO, _cams(), DT, rgb_format="webp")
    rec = Recorder(tmp_path / "b", SCENARIO, _cams(), DT)
    with pytest.raises(ValueError, match="robot 'ghost' is not in the manifest"):
        rec.write({"ghost": ticks[0]["tracker"]})
    raw = FrameBundle(**{**ticks[0]["tracker"].__dict__, "depth": np.full((H, W), 1.0001234, np.float32)})
    with pytest.raises(ValueError, match="not quantised"):
        rec.write({"tracker": raw})
    extra = FrameBundle(**{**ticks[0]["scout"].__dict__, "images": {"thermal_x": np.zeros((H, W), np.uint8)}})
    with pytest.raises(ValueError, match="camera 'thermal_x' is not in the manifest"):
        rec.write({"scout": extra})
    assert rec.n_ticks == 0
    rec.close()
    with pytest.raises(ValueError, match="closed"):
        rec.write(ticks[0])
    # overwrite replaces a recording wholesale
    _record(tmp_path / "b", ticks[:2], overwrite=True)
    assert len(ReplaySource(tmp_path / "b")) == 2


def test_recording_subset_of_robots_per_tick(tmp_path: Path, ticks) -> None:
    want = [{"scout": ticks[0]["scout"]}, ticks[1], {"tracker": ticks[2]["tracker"]}]
    rec = _record(tmp_path / "subset", want)
    _assert_ticks_equal(list(ReplaySource(rec)), want)


def test_summarise(recording: Path) -> None:
    s = summarise(recording)
    assert s["ticks"] == 5 and s["n_ticks_manifest"] == 5 and s["complete"] is True
    assert s["robots"] == ["tracker", "scout"]
    assert s["cameras"] == {"tracker": ["left", "right"], "scout": ["ir_left", "ir_right", "omni"]}
    assert s["format"] == FORMAT and s["version"] == VERSION and s["rgb_format"] == "png"
    total = sum(p.stat().st_size for p in recording.rglob("*") if p.is_file())
    assert s["bytes_on_disk"] == total > 0
    assert s["duration_s"] == pytest.approx(5 * DT)
    json.dumps(s)  # printable by a CLI
