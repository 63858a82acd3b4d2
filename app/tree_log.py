"""The per-tick snapshot log of a behaviour tree: which nodes changed status (or feedback) this tick.

Each trace line of ``run --trace`` carries a ``tree`` field written by :class:`TreeStatusLog`: a list
of ``{"path", "status", "feedback"}`` entries, the whole tree on a robot's first line and afterwards
only the nodes whose status or feedback message differs from the previous tick. Replaying the
entries in order with :func:`apply_changes` rebuilds every tick's full status map.

Definitions (the same as py-trees' ``SnapshotVisitor``):

- a node's status this tick is the status it had when it was ticked; a node that was not ticked
  this tick (a sequence stopped before it, a selector succeeded above it) counts as ``INVALID``
  with an empty feedback message, whatever stale value its ``status`` attribute still holds;
- a node is named by its path from the root, ``Mission/Perceive/Pipeline/CheckFrame``, because
  py-trees' node ids are UUIDs made afresh in every run. A path that would repeat (two siblings of
  one name) gets ``#2``, ``#3``, ... in pre-order, so every path is unique and stable across ticks
  and runs of the same tree.
"""

from __future__ import annotations

import uuid
from collections.abc import Iterable, Iterator, Mapping
from typing import Any

import py_trees

INVALID = py_trees.common.Status.INVALID.value
STATUSES = tuple(s.value for s in py_trees.common.Status)


def walk(root: py_trees.behaviour.Behaviour) -> Iterator[tuple[py_trees.behaviour.Behaviour, str, int]]:
    """Every node in pre-order (parents before children, children in order) with its unique path and depth."""
    seen: dict[str, int] = {}

    def visit(node: py_trees.behaviour.Behaviour, parent: str, depth: int):
        name = node.name.replace("/", "\u2215")  # a "/" in a name would look like a level; shown the same
        path = f"{parent}/{name}" if parent else name
        seen[path] = seen.get(path, 0) + 1
        if seen[path] > 1:
            path = f"{path}#{seen[path]}"
        yield node, path, depth
        for child in node.children:
            yield from visit(child, path, depth + 1)

    yield from visit(root, "", 0)


def node_paths(root: py_trees.behaviour.Behaviour) -> dict[uuid.UUID, str]:
    """Node id -> unique path, for turning a ``SnapshotVisitor.visited`` map into stable names."""
    return {node.id: path for node, path, _ in walk(root)}


def status_map(root: py_trees.behaviour.Behaviour, visited: Mapping[uuid.UUID, py_trees.common.Status]
               ) -> dict[str, dict[str, str]]:
    """This tick's full map, path -> {"status", "feedback"}; nodes not visited are INVALID with no feedback."""
    out = {}
    for node, path, _ in walk(root):
        status = visited.get(node.id)
        if status is None:
            out[path] = {"status": INVALID, "feedback": ""}
        else:
            out[path] = {"status": status.value, "feedback": str(node.feedback_message or "")}
    return out


class TreeStatusLog:
    """Keeps the previous tick's map and returns what changed; one per robot (per tree)."""

    def __init__(self) -> None:
        self.previous: dict[str, dict[str, str]] | None = None

    def changes(self, root: py_trees.behaviour.Behaviour,
                visited: Mapping[uuid.UUID, py_trees.common.Status]) -> list[dict[str, str]]:
        """Entries for the nodes whose status or feedback changed since the last call (all of them the first time)."""
        now = status_map(root, visited)
        before = self.previous or {}
        self.previous = now
        return [{"path": path, **entry} for path, entry in now.items() if before.get(path) != entry]


def apply_changes(state: dict[str, dict[str, str]], changes: Iterable[Mapping[str, Any]]) -> dict[str, dict[str, str]]:
    """Fold one tick's entries into the running full map (in place, also returned); order is kept from the
    first (full) line, so the map lists nodes in pre-order."""
    for entry in changes:
        state[str(entry["path"])] = {"status": str(entry["status"]), "feedback": str(entry.get("feedback") or "")}
    return state


def depth_of(path: str) -> int:
    """Depth of a node from its path (the root is 0; a ``/`` in a node's name is written as U+2215)."""
    return path.count("/")


def name_of(path: str) -> str:
    return path.rsplit("/", 1)[-1]
