"""``target-tracker replay TRACE``: a scripted run (lock, then the target lost at tick 12 and the recovery
started) told back as text, tick by tick; and the files it refuses."""

from __future__ import annotations

import json
import re

import pytest

from app.cli import main
from tests.tree_fixtures import LOSE_AT, write_trace


@pytest.fixture(scope="module")
def trace(tmp_path_factory):
    path = tmp_path_factory.mktemp("replay") / "trace.jsonl"
    write_trace(path)
    return path


def _blocks(out: str) -> dict[int, str]:
    """Tick number -> its block of text (header and node lines)."""
    parts = re.split(r"^(?=tick )", out, flags=re.M)
    return {int(p.split()[1]): p for p in parts if p.startswith("tick ")}


def test_summary_is_one_line_per_tick_with_mode_target_and_error(trace, capsys) -> None:
    assert main(["replay", str(trace)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 45 and lines[0].startswith("tick     0")
    assert "mode approaching" in lines[0] and "target tracking" in lines[0] and re.search(r"error +0\.\d+ m", lines[0])
    assert "target coasting" in lines[LOSE_AT] and "source -" in lines[LOSE_AT]
    assert any("mode going_to_last_known" in ln for ln in lines[LOSE_AT:])


def test_tree_shows_the_whole_tree_first_then_what_changed_and_why(trace, capsys) -> None:
    assert main(["replay", str(trace), "--tree"]) == 0
    blocks = _blocks(capsys.readouterr().out)
    assert sorted(blocks) == list(range(45))
    first = blocks[0]
    for name in ("Mission", "CheckFrame", "VerifyTrack", "GoToLastKnown", "HoldLost", "AvoidObstacles"):
        assert re.search(rf"^ +[+x*-] {name} ", first, re.M), name
    lost = blocks[LOSE_AT]
    assert re.search(r"^ {12}x TrackStep +FAILURE  tracker lost the target$", lost, re.M)
    assert re.search(r"^ {10}x Acquire +FAILURE  no detection of the target$", lost, re.M)
    assert re.search(r"^ {10}x KeepLock +FAILURE$", lost, re.M)
    assert re.search(r"^ {8}= Target +SUCCESS$", lost, re.M), "an unchanged ancestor, for context"
    assert re.search(r"^ {10}\+ NoTarget +SUCCESS  target coasting \(unseen for 0\.07 s\)$", lost, re.M)
    assert "HoldLost" not in lost, "nodes that did not change are left out"
    running = [b for b in blocks.values() if re.search(r"\* GoToLastKnown +RUNNING  [\d.]+ m to the last known", b)]
    assert running, "the recovery stage shows as running with its feedback"


def test_only_failures_and_a_tick_range(trace, capsys) -> None:
    assert main(["replay", str(trace), "--tree", "--only-failures", "--from-tick", "5", "--to-tick", "30"]) == 0
    blocks = _blocks(capsys.readouterr().out)
    assert blocks and all(5 <= k <= 30 for k in blocks) and LOSE_AT in blocks
    for block in blocks.values():
        symbols = re.findall(r"^ +([+x*-]) ", block, re.M)
        assert symbols and set(symbols) == {"x"}
    assert main(["replay", str(trace), "--from-tick", "40"]) == 0
    assert [ln.split()[1] for ln in capsys.readouterr().out.splitlines()] == ["40", "41", "42", "43", "44"]


def test_broken_lines_are_skipped_and_counted(trace, tmp_path, capsys) -> None:
    lines = trace.read_text().splitlines()
    bad = tmp_path / "bad.jsonl"
    bad.write_text("\n".join([lines[0], "{not json", *lines[1:10], '["a list"]', lines[10][:40]]) + "\n")
    assert main(["replay", str(bad), "--tree"]) == 0
    captured = capsys.readouterr()
    assert len(_blocks(captured.out)) == 10
    assert "skipped 3 broken lines (first: line 2)" in captured.err


def test_missing_file_old_trace_and_unknown_robot_are_refused_clearly(trace, tmp_path, capsys) -> None:
    assert main(["replay", str(tmp_path / "nope.jsonl")]) == 2
    assert "no trace at" in capsys.readouterr().err
    old = tmp_path / "old.jsonl"
    old.write_text("".join(json.dumps({k: v for k, v in json.loads(s).items() if k != "tree"}) + "\n"
                           for s in trace.read_text().splitlines()))
    assert main(["replay", str(old), "--tree"]) == 2
    err = capsys.readouterr().err
    assert "no tree statuses" in err and "older version" in err and "run the mission again" in err
    assert main(["replay", str(old)]) == 0, "the summary needs no tree field"
    capsys.readouterr()
    assert main(["replay", str(trace), "--robot", "nobody"]) == 2
    assert "no robot 'nobody' in the trace (robots: tracker)" in capsys.readouterr().err
    empty = tmp_path / "empty.jsonl"
    empty.write_text("")
    assert main(["replay", str(empty)]) == 2
    assert "no trace lines" in capsys.readouterr().err
