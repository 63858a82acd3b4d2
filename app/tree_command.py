"""``target-tracker tree``: the mission tree as configured, as text, graphviz source or a picture.

    target-tracker tree                              # unicode text (py-trees' display)
    target-tracker tree --format dot > tree.dot      # graphviz source; needs nothing installed
    target-tracker tree --format svg --out tree.svg  # drawn by graphviz's ``dot`` (Debian: graphviz)

In the graph each kind of node has its own shape and colour (sequence, selector, parallel,
decorator, action, condition) and a label with its name and kind, so a reader sees the control
flow without knowing py-trees' glyphs. A behaviour that declares blackboard reads but no writes
(``IsLocked``, ``Stale``, ``TargetInSight``) is drawn as a condition; every other leaf as an action.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
import sys
from pathlib import Path

import py_trees

from app.tree_log import walk

FORMATS = ("unicode", "ascii", "dot", "svg", "png")
NO_DOT = "graphviz's dot is not installed: apt-get install graphviz; --format dot prints the graph source"

# kind -> (graphviz shape, style, fill colour); the legend of the picture
STYLES = {
    "sequence": ("box", "filled", "#ffcc80"),
    "selector": ("octagon", "filled", "#80deea"),
    "parallel": ("parallelogram", "filled", "#fff59d"),
    "decorator": ("hexagon", "filled", "#e1bee7"),
    "condition": ("ellipse", "filled", "#bbdefb"),
    "action": ("box", "rounded,filled", "#c8e6c9"),
}


class GraphvizMissing(RuntimeError):
    """The ``dot`` program is not on PATH, so svg and png cannot be drawn."""


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--format", choices=FORMATS, default="unicode",
                        help="unicode or ascii text, graphviz dot source, or an svg/png picture (needs graphviz)")
    parser.add_argument("--out", type=Path, metavar="FILE", help="write to FILE instead of standard output "
                        "(required for png)")
    parser.add_argument("--config", type=Path, metavar="FILE", help="mission config TOML")
    parser.add_argument("--fleet", action="store_true",
                        help="the tree of a robot in a fleet (with the Fleet branch: share, gather, fuse, assign)")


def configured_tree(config_path: Path | None = None, fleet: bool = False) -> py_trees.behaviour.Behaviour:
    """The mission tree built from config with a stand-in detector (showing the tree needs no model)."""
    from app.config import load_mission_config
    from app.robot_runner import attach_fleet, build_context, make_robot_run
    from app.transport.inprocess import InProcessTransport
    from perception.cameras import PinholeCamera

    config = load_mission_config(config_path)
    camera = PinholeCamera.from_hfov(640, 480, 90.0).info(config.camera, (0.05, 0.03, 0.4), 0.0, "rgb", True)

    class _NoDetector:
        names = ("person", "robot")

        def detect(self, image):
            return []

    ctx = build_context("robot", camera, config, "person", (0.0, 0.0, 0.0), _NoDetector())
    if fleet:
        attach_fleet(ctx, InProcessTransport("robot"), lambda: 0.0)
    return make_robot_run(ctx).tree.root


def node_kind(node: py_trees.behaviour.Behaviour) -> str:
    """sequence, selector, parallel, decorator, condition or action."""
    if isinstance(node, py_trees.composites.Sequence):
        return "sequence"
    if isinstance(node, py_trees.composites.Selector):
        return "selector"
    if isinstance(node, py_trees.composites.Parallel):
        return "parallel"
    if isinstance(node, py_trees.decorators.Decorator):
        return "decorator"
    if getattr(type(node), "WRITES", None) == () and getattr(type(node), "READS", ()):
        return "condition"
    return "action"


def _detail(node: py_trees.behaviour.Behaviour, kind: str) -> str:
    if kind in ("sequence", "selector"):
        return f"{kind}{' (memory)' if getattr(node, 'memory', False) else ''}"
    if kind == "parallel":
        policy = type(getattr(node, "policy", None)).__name__
        return f"parallel: {policy}" if policy != "NoneType" else "parallel"
    cls = type(node).__name__
    return kind if cls == node.name else f"{kind}: {cls}"


def _esc(text: str) -> str:
    return text.replace("\\", "\\\\").replace('"', '\\"')


def _quote(text: str) -> str:
    return f'"{_esc(text)}"'


def dot_source(root: py_trees.behaviour.Behaviour) -> str:
    """Graphviz source for the tree: one node per behaviour (keyed by its unique path), edges parent -> child."""
    out = ["digraph mission {",
           '  graph [rankdir=TB, ordering=out, nodesep=0.25, ranksep=0.45, fontname="Helvetica"];',
           '  node [fontname="Helvetica", fontsize=11, penwidth=1.2];',
           '  edge [arrowsize=0.7, color="#555555"];']
    paths: dict[int, str] = {}
    edges = []
    for node, path, _ in walk(root):
        paths[id(node)] = path
        kind = node_kind(node)
        shape, style, fill = STYLES[kind]
        label = f'"{_esc(node.name)}\\n{_esc(_detail(node, kind))}"'  # two lines: name, then kind
        out.append(f"  {_quote(path)} [label={label}, "
                   f"shape={shape}, style={_quote(style)}, fillcolor={_quote(fill)}];")
        if node.parent is not None and id(node.parent) in paths:
            edges.append(f"  {_quote(paths[id(node.parent)])} -> {_quote(path)};")
    return "\n".join(out + edges + ["}"]) + "\n"


def render(source: str, fmt: str) -> bytes:
    """Draw dot source as svg or png with graphviz's ``dot``; GraphvizMissing where it is not installed."""
    dot = shutil.which("dot")
    if dot is None:
        raise GraphvizMissing(NO_DOT)
    res = subprocess.run([dot, f"-T{fmt}"], input=source.encode(), capture_output=True, check=False, timeout=60)
    if res.returncode != 0:
        raise RuntimeError(f"dot -T{fmt} failed: {res.stderr.decode(errors='replace').strip()}")
    return res.stdout


def run(args: argparse.Namespace) -> int:
    from app.config import ConfigError

    if args.format == "png" and args.out is None:
        print("tree: --format png writes a binary picture: give --out FILE.png", file=sys.stderr)
        return 2
    try:
        root = configured_tree(args.config, fleet=getattr(args, "fleet", False))
    except ConfigError as exc:
        for line in exc.problems:
            print(f"{exc.source}: {line}", file=sys.stderr)
        return 2
    if args.format in ("unicode", "ascii"):
        text = (py_trees.display.unicode_tree if args.format == "unicode" else py_trees.display.ascii_tree)(root)
        data: bytes = (text + "\n").encode()
    else:
        source = dot_source(root)
        try:
            data = source.encode() if args.format == "dot" else render(source, args.format)
        except GraphvizMissing as exc:
            print(f"tree: {exc}", file=sys.stderr)
            return 2
        except RuntimeError as exc:
            print(f"tree: {exc}", file=sys.stderr)
            return 1
    if args.out is None:
        sys.stdout.write(data.decode())
        return 0
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_bytes(data)
    print(f"wrote {args.out}")
    return 0
