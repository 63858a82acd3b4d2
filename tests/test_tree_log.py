"""The per-tick tree log (the trace's ``tree`` field): full on the first line, changes after, and folding the
changes back gives every tick's full status map, equal to py-trees' SnapshotVisitor's."""

from __future__ import annotations

import json

import py_trees
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.tree_log import TreeStatusLog, apply_changes, node_paths, status_map, walk
from tests.tree_fixtures import LOSE_AT, drive, write_trace

Status = py_trees.common.Status


@pytest.fixture(scope="module")
def ticks():
    return drive(45)


def test_first_line_has_every_node_and_later_lines_only_changes(ticks) -> None:
    (first, expected0), rest = ticks[0], ticks[1:]
    paths = [e["path"] for e in first["tree"]]
    assert sorted(paths) == sorted(expected0) and len(paths) == len(set(paths)) > 25, "every node, once"
    assert all(p.rsplit("/", 1)[0] in paths[:i] for i, p in enumerate(paths) if "/" in p), "parents first"
    state = apply_changes({}, first["tree"])
    for line, _ in rest:
        assert 0 < len(line["tree"]) < len(first["tree"])
        for entry in line["tree"]:  # each entry is a real change against the tick before
            assert state[entry["path"]] != {"status": entry["status"], "feedback": entry["feedback"]}
        apply_changes(state, line["tree"])


def test_replaying_the_changes_rebuilds_the_snapshot_visitors_statuses_every_tick(ticks) -> None:
    state: dict = {}
    for line, expected in ticks:
        apply_changes(state, line["tree"])
        assert {p: e["status"] for p, e in state.items()} == expected, f"tick {line['tick']}"
    statuses = {(p.rsplit("/", 1)[-1], s) for _, exp in ticks for p, s in exp.items()}
    assert {("TrackStep", "FAILURE"), ("GoToLastKnown", "RUNNING"), ("Stop", "INVALID")} <= statuses


def test_the_log_says_why_the_track_was_lost(ticks) -> None:
    line = ticks[LOSE_AT][0]
    by_name = {e["path"].rsplit("/", 1)[-1]: e for e in line["tree"]}
    assert by_name["TrackStep"]["status"] == "FAILURE"
    assert by_name["TrackStep"]["feedback"] == "tracker lost the target"
    assert by_name["Acquire"]["feedback"] == "no detection of the target"
    assert by_name["NoTarget"]["status"] == "SUCCESS" and "coasting" in by_name["NoTarget"]["feedback"]


def test_run_mission_writes_the_tree_field_in_the_trace(tmp_path) -> None:
    lines = write_trace(tmp_path / "t.jsonl")
    written = [json.loads(s) for s in (tmp_path / "t.jsonl").read_text().splitlines()]
    assert len(written) == len(lines) == 45
    assert [ln["tree"] for ln in written] == [ln["tree"] for ln in lines]
    n = len(written[0]["tree"])
    assert n > 25 and all(0 < len(ln["tree"]) < n for ln in written[1:])


def _small_tree() -> py_trees.behaviour.Behaviour:
    return py_trees.composites.Selector("Root", memory=False, children=[
        py_trees.behaviours.Failure("A"), py_trees.behaviours.Success("A"),
        py_trees.composites.Sequence("a/b", memory=False, children=[py_trees.behaviours.Running("A")])])


def test_paths_are_unique_and_the_same_in_every_build() -> None:
    one, two = _small_tree(), _small_tree()
    paths = list(node_paths(one).values())
    assert paths == ["Root", "Root/A", "Root/A#2", "Root/a\u2215b", "Root/a\u2215b/A"]
    assert paths == list(node_paths(two).values()) and set(node_paths(one)) != set(node_paths(two))
    assert [d for _, _, d in walk(one)] == [0, 1, 1, 1, 2]


def test_a_node_not_ticked_this_tick_is_invalid_whatever_its_stale_status() -> None:
    root = _small_tree()
    tree = py_trees.trees.BehaviourTree(root)
    snap = py_trees.visitors.SnapshotVisitor()
    tree.visitors.append(snap)
    tree.tick()  # Root: A fails, A#2 succeeds; the sequence is not reached
    root.children[2].status = Status.FAILURE  # a stale value left on an unvisited node
    m = status_map(root, snap.visited)
    assert m["Root/A"]["status"] == "FAILURE" and m["Root/A#2"]["status"] == "SUCCESS"
    assert m["Root/a\u2215b"] == {"status": "INVALID", "feedback": ""}


@settings(max_examples=60, deadline=None)
@given(st.lists(st.lists(st.tuples(st.sampled_from(["SUCCESS", "FAILURE", "RUNNING", None]),
                                   st.sampled_from(["", "x", "y"])), min_size=5, max_size=5), min_size=1, max_size=12))
def test_folding_the_changes_gives_back_every_ticks_map(ticks) -> None:
    root = _small_tree()
    nodes = [n for n, _, _ in walk(root)]
    log, state = TreeStatusLog(), {}
    for tick in ticks:
        visited = {}
        for node, (status, feedback) in zip(nodes, tick, strict=True):
            node.feedback_message = feedback
            if status is not None:
                visited[node.id] = Status(status)
        apply_changes(state, log.changes(root, visited))
        assert state == status_map(root, visited)
