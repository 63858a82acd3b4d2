"""The command line: clear refusals with exit status 2, and the simulator/recording round trip."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

from app.cli import main

BAD = """
name = "bad"
seed = 1
duration_s = -3
dt_s = 0.1
[world]
size_m = [8.0, 6.0]
[[world.obstacles]]
kind = "box"
center_m = [2.0, 3.0]
size_m = [1.0, 1.0, 1.0]
colour = [1, 2, 3]
[target]
kind = "human"
waypoints_m = [[9.5, 1.0]]
[[robots]]
name = "tracker"
start_pose = [2.0, 3.0, 0.0]
"""


def test_validate_refuses_a_bad_scenario_with_one_line_per_problem(tmp_path, capsys) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(BAD)
    assert main(["scenario", "validate", str(f)]) == 2
    out = capsys.readouterr().out
    lines = [line for line in out.splitlines() if line]
    assert any("duration_s: must be > 0" in line for line in lines)
    assert any("world.obstacles[0].colour: unknown key (did you mean 'color'?)" in line for line in lines)
    assert any("target.waypoints_m[0]" in line and "outside the world" in line for line in lines)
    assert any("robots[0].start_pose" in line and "inside obstacle 0" in line for line in lines)
    assert "Traceback" not in out


def test_validate_accepts_every_shipped_scenario(capsys) -> None:
    assert main(["scenario", "validate", "square", "hide_and_seek", "bystander", "tmf_two_robots"]) == 0


def test_sim_refuses_a_bad_scenario_before_running(tmp_path, capsys) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(BAD)
    assert main(["sim", str(f), "--record", str(tmp_path / "rec")]) == 2
    assert not (tmp_path / "rec").exists()
    assert "duration_s" in capsys.readouterr().err


def test_sim_records_a_stream_that_verifies(tmp_path, capsys) -> None:
    rec, report = tmp_path / "rec", tmp_path / "report.json"
    assert main(["sim", "square", "--max-ticks", "4", "--record", str(rec), "--report", str(report), "--quiet"]) == 0
    summary = json.loads(report.read_text())
    assert summary["ticks"] == 4 and summary["robots"]["tracker"]["collision_ticks"] == 0
    assert summary["robots"]["tracker"]["target_visible_share"]["left"] == 1.0
    assert main(["recording", "verify", str(rec)]) == 0
    (rec / "frames" / "000002" / "tracker_right.png").unlink()
    assert main(["recording", "verify", str(rec)]) == 1
    assert "tick 2" in capsys.readouterr().out


def test_python_dash_m_app_is_the_same_command() -> None:
    res = subprocess.run([sys.executable, "-m", "app", "scenario", "list"], capture_output=True, text=True,
                         cwd=Path(__file__).parents[1], check=False)
    assert res.returncode == 0 and "tmf_two_robots" in res.stdout


def test_run_replays_a_recorded_fixture_stream(tmp_path, capsys) -> None:
    rec, report = tmp_path / "rec", tmp_path / "report.json"
    assert main(["sim", "square", "--max-ticks", "20", "--record", str(rec), "--quiet"]) == 0
    assert main(["run", str(rec), "--quiet", "--report", str(report), "--trace", str(tmp_path / "t.jsonl")]) == 0
    out = json.loads(report.read_text())
    assert out["ticks"] == 20 and out["estimate_coverage"] > 0.8 and out["rmse_m"] < 0.15
    assert len((tmp_path / "t.jsonl").read_text().splitlines()) == 20


def test_run_refuses_a_bad_config_before_anything_starts(tmp_path, capsys) -> None:
    cfg = tmp_path / "mission.toml"
    cfg.write_text("[follow]\nstandof_m = 2\n")
    assert main(["run", "square", "--config", str(cfg), "--trace", str(tmp_path / "t.jsonl")]) == 2
    assert "follow.standof_m: unknown key (did you mean 'standoff_m'?)" in capsys.readouterr().err
    assert not (tmp_path / "t.jsonl").exists()


def test_tree_prints_the_mission_tree(capsys) -> None:
    assert main(["tree", "--format", "ascii"]) == 0
    out = capsys.readouterr().out
    for node in ("Mission", "VerifyTrack", "ConfirmLock", "GoToLastKnown", "Search", "AvoidObstacles"):
        assert node in out
