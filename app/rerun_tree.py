"""The behaviour tree and its blackboard as recording data: graph layout, status colours, the text tree,
and the blackboard keys the tree read and wrote in one tick.

Node ids are the node paths of the trace's ``tree`` field (``app/tree_log.py``), so a node in the
recording and the same node in the trace have one name.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

import numpy as np
import py_trees

from app.tree_log import walk
from perception.frames import FrameBundle

STATUS_COLOURS = {"SUCCESS": (40, 180, 40), "FAILURE": (220, 50, 50), "RUNNING": (60, 120, 240),
                  "INVALID": (150, 150, 150)}
STATUS_BY_COLOUR = {v: k for k, v in STATUS_COLOURS.items()}
_GLYPH = {"SUCCESS": "\u2713", "FAILURE": "\u2715", "RUNNING": "*", "INVALID": "-"}
_WRITES = ("WRITE", "INITIALISED", "ACCESSED", "UNSET")


@dataclasses.dataclass(frozen=True)
class TreeLayout:
    """A tree's nodes in pre-order: ids (paths), names, depths, type symbols and drawing positions."""

    ids: list[str]
    names: list[str]
    depths: list[int]
    symbols: list[str]
    positions: np.ndarray  # (N, 2): x by leaf order, y by depth
    edges: list[tuple[str, str]]


def tree_layout(root: py_trees.behaviour.Behaviour, dx: float = 130.0, dy: float = 90.0) -> TreeLayout:
    """Positions for a tidy top-down drawing: depth sets y (root at the top); leaves take consecutive x
    slots in pre-order and each parent sits midway over its first and last child, so edges never cross."""
    nodes = list(walk(root))
    index = {id(n): i for i, (n, _, _) in enumerate(nodes)}
    x = np.zeros(len(nodes))
    slot = [0]

    def place(node: py_trees.behaviour.Behaviour) -> float:
        i = index[id(node)]
        if not node.children:
            x[i] = slot[0] * dx
            slot[0] += 1
        else:
            xs = [place(c) for c in node.children]
            x[i] = 0.5 * (xs[0] + xs[-1])
        return float(x[i])

    place(root)
    ids = [p for _, p, _ in nodes]
    return TreeLayout(
        ids=ids, names=[n.name for n, _, _ in nodes], depths=[d for _, _, d in nodes],
        symbols=[_symbol(n) for n, _, _ in nodes],
        positions=np.column_stack([x, [d * dy for _, _, d in nodes]]).astype(np.float32),
        edges=[(ids[index[id(n)]], ids[index[id(c)]]) for n, _, _ in nodes for c in n.children])


def _symbol(b: py_trees.behaviour.Behaviour) -> str:
    s = py_trees.display.unicode_symbols
    if isinstance(b, py_trees.composites.Parallel):
        return s["parallel"]
    if isinstance(b, py_trees.decorators.Decorator):
        return s["decorator"]
    if isinstance(b, py_trees.composites.Sequence):
        return s["sequence_with_memory" if b.memory else "sequence_without_memory"]
    if isinstance(b, py_trees.composites.Selector):
        return s["selector_with_memory" if b.memory else "selector_without_memory"]
    return s["behaviour"]


def node_rows(layout: TreeLayout, state: Mapping[str, Mapping[str, str]], feedback_chars: int = 40
              ) -> tuple[list[str], list[tuple[int, int, int]]]:
    """Graph labels (name, and the feedback message under it) and status colours, in layout order."""
    labels, colours = [], []
    for node_id, name in zip(layout.ids, layout.names, strict=True):
        s = state.get(node_id) or {"status": "INVALID", "feedback": ""}
        fb = s.get("feedback") or ""
        labels.append(f"{name}\n{clip(fb, feedback_chars)}" if fb else name)
        colours.append(STATUS_COLOURS.get(s.get("status", "INVALID"), STATUS_COLOURS["INVALID"]))
    return labels, colours


def text_tree(layout: TreeLayout, state: Mapping[str, Mapping[str, str]]) -> str:
    """The tree as py-trees prints it with statuses (``unicode_tree(visited=...)``), from the status map."""
    lines = []
    for node_id, name, depth, sym in zip(layout.ids, layout.names, layout.depths, layout.symbols, strict=True):
        s = state.get(node_id) or {"status": "INVALID", "feedback": ""}
        line = f"{'    ' * depth}{sym} {name}"
        if s.get("status", "INVALID") != "INVALID":
            line += f" [{_GLYPH.get(s['status'], '?')}]"
            if s.get("feedback"):
                line += f" -- {s['feedback']}"
        lines.append(line)
    return "\n".join(lines)


def blackboard_activity(robots: set[str]) -> dict[str, dict[str, dict[str, list[str]]]]:
    """This tick's blackboard activity by robot and key (who wrote it, who read it); clears the stream.

    Needs ``py_trees.blackboard.Blackboard.enable_activity_stream()``; returns {} without it.
    """
    stream = py_trees.blackboard.Blackboard.activity_stream
    if stream is None:
        return {}
    out: dict[str, dict[str, dict[str, list[str]]]] = {}
    for item in stream.data:
        parts = item.key.split("/", 2)
        if len(parts) < 3 or parts[1] not in robots:
            continue
        kind = "written" if item.activity_type in _WRITES else "read" if item.activity_type == "READ" else None
        if kind is None:
            continue
        entry = out.setdefault(parts[1], {}).setdefault(parts[2], {"read": [], "written": []})
        who = item.client_name.rsplit("/", 1)[-1]
        if who not in entry[kind]:
            entry[kind].append(who)
    stream.clear()
    return out


def blackboard_markdown(robot: str, activity: Mapping[str, Mapping[str, list[str]]]) -> str:
    """A table of the keys used this tick with their value after the tick, writers and readers."""
    storage = py_trees.blackboard.Blackboard.storage
    rows = ["| key | value after the tick | written by | read by |", "| --- | --- | --- | --- |"]
    for key in sorted(activity):
        a = activity[key]
        value = short_value(storage.get(f"/{robot}/{key}")).replace("|", "\\|")
        rows.append(f"| `{key}` | {value} | {', '.join(a['written'])} | {', '.join(a['read'])} |")
    return f"Blackboard keys the tree of **{robot}** wrote and read this tick\n\n" + "\n".join(rows)


def clip(text: str, n: int) -> str:
    return text if len(text) <= n else text[: n - 1] + "\u2026"


def short_value(v: Any, depth: int = 0) -> str:
    """A blackboard value in a few characters (frames and images are summarised, not printed)."""
    if v is None or isinstance(v, (bool, int)):
        return str(v)
    if isinstance(v, str):
        return clip(repr(v), 60)
    if isinstance(v, float):
        return f"{v:.3f}"
    if isinstance(v, FrameBundle):
        return f"FrameBundle(t={v.t:.2f}, tick={v.tick}, images={sorted(v.images)})"
    if isinstance(v, np.ndarray):
        if v.size <= 9 and v.dtype.kind in "fiub" and v.ndim <= 2:
            rows = v.reshape(1, -1).tolist() if v.ndim < 2 else v.tolist()
            text = "; ".join(", ".join(f"{x:.3g}" for x in row) for row in rows)
            return f"[{text}]"
        return f"array{tuple(v.shape)}"
    if isinstance(v, (np.floating, np.integer)):
        return short_value(v.item(), depth)
    if isinstance(v, (tuple, list)):
        if depth > 1 or len(v) > 6:
            return f"{type(v).__name__}[{len(v)}]"
        inner = ", ".join(short_value(x, depth + 1) for x in v)
        return clip(f"({inner})" if isinstance(v, tuple) else f"[{inner}]", 80)
    if dataclasses.is_dataclass(v) and not isinstance(v, type) and depth < 1:
        inner = ", ".join(f"{f.name}={short_value(getattr(v, f.name), depth + 1)}" for f in dataclasses.fields(v)[:4])
        return clip(f"{type(v).__name__}({inner})", 80)
    return type(v).__name__
