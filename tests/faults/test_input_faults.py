"""Fault injection: what a user types or hands over. Each case names its fault and asserts the outcome: one line
naming the problem and exit status 2 before anything runs, or a counted skip with the run carried on.

These are the faults a first hour of trying to break target-tracker found (issue 22); the table in the README
("What happens when things go wrong") lists them with these tests.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from app import strict_json
from app.cli import main
from sim_fixtures.scenario import SCENARIO_DIR

SQUARE = SCENARIO_DIR / "square.toml"


def refused(capsys, argv: list[str], *needles: str) -> str:
    """``argv`` exits 2 with a message (stderr) naming every needle, and no traceback."""
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err
    for needle in needles:
        assert needle in err, (needle, err)
    return err


def config(tmp_path: Path, text: str) -> str:
    path = tmp_path / "mission.toml"
    path.write_text(text)
    return str(path)


@pytest.mark.parametrize("text, key", [
    ("[follow]\nstandoff_m = nan\n", "follow.standoff_m"),
    ("rate_hz = nan\n", "rate_hz"),
    ("rate_hz = inf\n", "rate_hz"),
    ("[fleet]\nlease_s = nan\n", "fleet.lease_s"),
    ("[avoid]\nmap_every = 0\n", "avoid.map_every"),
    ("[detector]\nthreads = 100000\n", "detector.threads"),
    ("[detector]\ntarget_class = \"dog\"\n", "detector.target_class"),
    ("[tracking]\niou_min = 2.0\n", "tracking.iou_min"),
])
def test_a_config_number_or_name_out_of_range_is_refused_naming_its_key(tmp_path, capsys, text, key) -> None:
    err = refused(capsys, ["run", "square", "--config", config(tmp_path, text), "--max-ticks", "3", "--quiet",
                           "--realtime"], key)
    assert len(err.strip().splitlines()) == 1


def test_a_nan_lease_with_zenoh_is_refused_before_the_transport_opens(tmp_path, capsys) -> None:
    refused(capsys, ["run", "tmf_two_robots", "--config", config(tmp_path, "[fleet]\nlease_s = nan\n"),
                     "--transport", "zenoh", "--max-ticks", "3", "--quiet"], "fleet.lease_s")


def test_non_utf8_scenario_binary_config_and_a_folder_as_config(tmp_path, capsys) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"\xff\xfe\x00name = 1")
    refused(capsys, ["run", str(bad), "--quiet"], "not UTF-8")
    refused(capsys, ["sim", str(bad), "--quiet"], "not UTF-8")
    binary = tmp_path / "bin.toml"
    binary.write_bytes(bytes(range(256)))
    refused(capsys, ["run", "square", "--config", str(binary), "--quiet"], "not UTF-8")
    refused(capsys, ["run", "square", "--config", str(tmp_path), "--quiet"], "is a directory")


@pytest.mark.parametrize("ticks", ["0", "-5", "x"])
def test_max_ticks_below_one_is_refused(capsys, ticks) -> None:
    with pytest.raises(SystemExit) as exc:  # argparse: usage and one error line, status 2
        main(["run", "square", "--max-ticks", ticks, "--quiet"])
    assert exc.value.code == 2
    assert "--max-ticks" in capsys.readouterr().err


def test_output_paths_are_checked_before_the_run(tmp_path, capsys) -> None:
    refused(capsys, ["run", "square", "--max-ticks", "2", "--trace", str(tmp_path / "no" / "t.jsonl"), "--quiet"],
            "--trace", "does not exist")
    refused(capsys, ["run", "square", "--max-ticks", "2", "--report", str(tmp_path), "--quiet"],
            "--report", "is a folder")
    refused(capsys, ["run", "square", "--max-ticks", "2", "--record", str(tmp_path / "no" / "x.rrd"), "--quiet"],
            "--record", "does not exist")
    refused(capsys, ["sim", "square", "--max-ticks", "2", "--report", str(tmp_path), "--quiet"], "--report")


def scenario_with(tmp_path: Path, old: str, new: str) -> str:
    text = SQUARE.read_text()
    assert old in text
    path = tmp_path / "edited.toml"
    path.write_text(text.replace(old, new, 1))
    return str(path)


def test_a_time_step_that_means_billions_of_ticks_is_refused(tmp_path, capsys) -> None:
    path = scenario_with(tmp_path, "dt_s = 0.0666667", "dt_s = 1e-9")
    refused(capsys, ["run", path, "--quiet"], "dt_s", "ticks")


def test_a_camera_of_a_hundred_thousand_pixels_a_side_is_refused(tmp_path, capsys) -> None:
    path = scenario_with(tmp_path, 'sensors = ["stereo"]', 'sensors = ["stereo"]\nstereo = { width = 100000 }')
    refused(capsys, ["run", path, "--quiet"], "width", "8192")
    assert main(["scenario", "validate", path]) == 2


def test_max_ticks_past_the_scenario_says_where_it_stops(tmp_path, capsys) -> None:
    short = scenario_with(tmp_path, "duration_s = 60.0", "duration_s = 0.3")
    assert main(["run", short, "--max-ticks", "1000", "--quiet"]) == 0
    out = capsys.readouterr()
    assert "past" in out.err and "(4 ticks)" in out.err  # 0.3 s at 15 Hz
    assert ": 4 ticks" in out.out


def test_sim_does_not_replace_a_recording_unless_told(tmp_path, capsys) -> None:
    rec = tmp_path / "rec"
    assert main(["sim", "square", "--max-ticks", "2", "--record", str(rec), "--quiet"]) == 0
    before = (rec / "manifest.json").read_text()
    refused(capsys, ["sim", "square", "--max-ticks", "3", "--record", str(rec), "--quiet"], "--overwrite")
    assert (rec / "manifest.json").read_text() == before
    assert main(["sim", "square", "--max-ticks", "3", "--record", str(rec), "--quiet", "--overwrite"]) == 0
    assert json.loads((rec / "manifest.json").read_text())["n_ticks"] == 3


def test_an_interrupted_recording_is_not_marked_complete(tmp_path, monkeypatch) -> None:
    from app.sim_command import run_sim
    from sim_fixtures.scenario import load_scenario
    from sim_fixtures.simulator import Simulator

    real_step, count = Simulator.step, [0]

    def step(self, *a, **kw):
        count[0] += 1
        if count[0] == 4:
            raise KeyboardInterrupt
        return real_step(self, *a, **kw)

    monkeypatch.setattr(Simulator, "step", step)
    rec = tmp_path / "rec"
    with pytest.raises(KeyboardInterrupt):
        run_sim(load_scenario("square"), record=rec, max_ticks=10, progress=False)
    manifest = json.loads((rec / "manifest.json").read_text())
    assert manifest["complete"] is False and manifest["n_ticks"] == 4
    assert "KeyboardInterrupt" in manifest["error"]


def test_replay_skips_and_counts_lines_with_wrongly_typed_fields(tmp_path, capsys) -> None:
    trace = tmp_path / "t.jsonl"
    assert main(["run", "square", "--max-ticks", "4", "--trace", str(trace), "--quiet"]) == 0
    lines = [json.loads(x) for x in trace.read_text().splitlines()]
    lines[1]["mode"], lines[2]["robot_pose"], lines[3]["tree"] = 7, "here", 5
    trace.write_text("".join(json.dumps(ln) + "\n" for ln in lines))
    capsys.readouterr()
    assert main(["replay", str(trace)]) == 0
    out = capsys.readouterr()
    assert "skipped 3 broken lines (first: line 2)" in out.err and "Traceback" not in out.err
    assert main(["replay", str(trace), "--tree"]) == 0


def test_reports_and_traces_are_strict_json() -> None:
    text = strict_json.dumps({"rmse_m": math.inf, "m": [math.nan, 1.0], "ok": 2.5})

    def refuse(name: str):
        raise AssertionError(f"{name} in strict JSON")

    assert json.loads(text, parse_constant=refuse) == {"rmse_m": None, "m": [None, 1.0], "ok": 2.5}


def test_a_trace_names_what_it_ran(tmp_path) -> None:
    trace = tmp_path / "t.jsonl"
    assert main(["run", "square", "--max-ticks", "2", "--trace", str(trace), "--quiet"]) == 0
    first, second = (json.loads(x) for x in trace.read_text().splitlines())
    assert Path(first["source"]) == SQUARE.resolve() and "source" not in second
