"""``target-tracker plot TRACE --out run.png``: a picture of a real (short) run of the square scenario, with
the scenario read from the report beside the trace; the events it marks; what it refuses."""

from __future__ import annotations

import json
import shutil

import cv2
import numpy as np
import pytest

from app.cli import main
from app.viz.plot_run import COLOURS, MODE_COLOURS, events


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("square")
    assert main(["run", "square", "--max-ticks", "30", "--trace", str(d / "trace.jsonl"),
                 "--report", str(d / "report.json"), "--quiet"]) == 0
    return d


def _colours(img: np.ndarray) -> int:
    packed = img.reshape(-1, 3).astype(np.int32) @ np.array([1, 256, 65536], np.int32)
    return len(np.unique(packed))


def _count(img: np.ndarray, bgr) -> int:
    return int(np.all(img == np.array(bgr, np.uint8), axis=-1).sum())


def test_the_picture_is_written_the_right_size_and_not_blank(run_dir, capsys) -> None:
    out = run_dir / "run.png"
    assert main(["plot", str(run_dir / "trace.jsonl"), "--out", str(out)]) == 0  # scenario from report.json
    assert f"wrote {out}: tracker, 30 ticks" in capsys.readouterr().out
    img = cv2.imread(str(out))
    assert img is not None and img.shape[1] == 1000 and 900 < img.shape[0] < 1300
    assert _colours(img) > 50, "lines, text, fills: many colours"
    assert (img != 255).any(axis=-1).mean() > 0.2, "more than a white page"
    room = img[: int(0.7 * img.shape[0])]  # title, top view, legend
    assert _count(room, COLOURS["target"]) > 30 and _count(room, COLOURS["estimate"]) > 30
    assert _count(room, COLOURS["robot"]) > 30 and _count(room, COLOURS["wall"]) > 1000
    # the square's shelf (a 0.6 x 0.9 m box) and bin (a cylinder of radius 0.25 m) have no colour: grey
    scale = 920 / 8.0  # px per metre: the 8 m room across 1000 px less the margins
    assert _count(room, COLOURS["obstacle"]) > 0.8 * (0.6 * 0.9 + np.pi * 0.25**2) * scale**2
    lower = img[int(0.7 * img.shape[0]):]
    assert _count(lower, COLOURS["error"]) > 30, "the error curve"
    assert _count(lower, MODE_COLOURS["tracking"]) > 5000, "the mode band"
    jpg = run_dir / "run.jpg"
    assert main(["plot", str(run_dir / "trace.jsonl"), "--out", str(jpg), "--scenario", "square",
                 "--width", "640"]) == 0
    assert cv2.imread(str(jpg)).shape[1] == 640


def test_lost_and_reacquired_events() -> None:
    lines = [{"target_box": b, "target_status": s} for b, s in
             [(None, "waiting"), ([1, 2, 3, 4], "tracking"), ([1, 2, 3, 4], "tracking"), (None, "coasting"),
              (None, "lost"), ([1, 2, 3, 4], "reacquiring"), (None, "coasting"), ([1, 2, 3, 4], "tracking")]]
    ev = events(lines)
    assert ev.lost == [3, 6] and ev.reacquired == [5, 7]


def test_a_trace_alone_names_its_scenario(run_dir, tmp_path) -> None:
    alone = tmp_path / "trace.jsonl"
    shutil.copy(run_dir / "trace.jsonl", alone)
    first = json.loads(alone.read_text().splitlines()[0])
    assert first["source"].endswith("square.toml")
    assert main(["plot", str(alone), "--out", str(tmp_path / "a.png")]) == 0  # no report beside it, no --scenario
    assert (tmp_path / "a.png").stat().st_size > 0


def test_the_scenario_must_be_known_and_bad_arguments_are_refused(run_dir, tmp_path, capsys) -> None:
    alone = tmp_path / "trace.jsonl"  # a trace that does not name its scenario (written before traces did)
    lines = [json.loads(x) for x in (run_dir / "trace.jsonl").read_text().splitlines()]
    alone.write_text("".join(json.dumps({k: v for k, v in ln.items() if k != "source"}) + "\n" for ln in lines))
    assert main(["plot", str(alone), "--out", str(tmp_path / "a.png")]) == 2
    assert "no report.json beside it): pass --scenario" in capsys.readouterr().err
    (tmp_path / "report.json").write_text(json.dumps({"scenario": "scripted"}))
    assert main(["plot", str(alone), "--out", str(tmp_path / "a.png")]) == 2
    assert "names scenario 'scripted', which cannot be loaded" in capsys.readouterr().err
    assert main(["plot", str(alone), "--out", str(tmp_path / "a.png"), "--scenario", "nosuch"]) == 2
    assert "nosuch" in capsys.readouterr().err
    assert main(["plot", str(alone), "--out", str(tmp_path / "a.gif"), "--scenario", "square"]) == 2
    assert "must end in .png" in capsys.readouterr().err
    assert main(["plot", str(alone), "--out", str(tmp_path / "a.png"), "--scenario", "square", "--robot", "x"]) == 2
    assert "no robot 'x'" in capsys.readouterr().err
    assert main(["plot", str(tmp_path / "none.jsonl"), "--out", str(tmp_path / "a.png"), "--scenario", "square"]) == 2
    assert "no trace at" in capsys.readouterr().err
    assert not (tmp_path / "a.png").exists()
