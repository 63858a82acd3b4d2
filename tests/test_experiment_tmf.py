"""TMF experiment (Tables IV, V, VII) on the first 130 ticks of tmf_two_robots (all three static ranges)."""

from __future__ import annotations

import argparse
import json
import math

import pytest

from app import experiment_tmf as tmf

N_TICKS = 130  # long range (1701 mm) on ticks 0-50, medium (1300 mm) ~60-110, close (762 mm) from ~119


@pytest.fixture(scope="module")
def result() -> dict:
    return tmf.run_experiment(max_ticks=N_TICKS, progress=False)


def _finite_or_none(v) -> bool:
    return v is None or (isinstance(v, float) and math.isfinite(v))


def test_structure(result):
    assert set(result["ranges"]) == {"close", "medium", "long"}
    for entry in result["ranges"].values():
        for key in ("stereo_mm", "od_fusion_mm", "average_mm", "map_mm", "n"):
            assert key in entry
            assert _finite_or_none(entry[key]) or key == "n"
    for key in ("stereo_mm", "od_fusion_mm", "weighted_mm", "n"):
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
