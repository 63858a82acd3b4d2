"""``target-tracker tree``: text views as before, graphviz source with every node, svg and png where graphviz's
``dot`` is installed, and a clear refusal where it is not."""

from __future__ import annotations

import re
import shutil

import cv2
import numpy as np
import py_trees
import pytest

from app.cli import main
from app.tree_command import NO_DOT, configured_tree, node_kind
from app.tree_log import walk

HAS_DOT = shutil.which("dot") is not None


@pytest.fixture(scope="module")
def root():
    return configured_tree()


def test_text_formats_are_py_trees_own_displays(root, capsys) -> None:
    assert main(["tree"]) == 0
    assert capsys.readouterr().out == py_trees.display.unicode_tree(root) + "\n"
    assert main(["tree", "--format", "ascii"]) == 0
    out = capsys.readouterr().out
    assert out == py_trees.display.ascii_tree(root) + "\n" and "[o] Perceive" in out


def test_dot_source_has_every_node_and_edge_with_its_kind(root, capsys) -> None:
    assert main(["tree", "--format", "dot"]) == 0
    src = capsys.readouterr().out
    nodes = list(walk(root))
    declared = re.findall(r'^  "([^"]+)" \[label="([^"]+)", shape=(\w+)', src, re.M)
    assert [p for p, _, _ in declared] == [p for _, p, _ in nodes]
    assert len(re.findall(r"->", src)) == len(nodes) - 1
    shapes = {p.rsplit("/", 1)[-1]: (label, shape) for p, label, shape in declared}
    assert shapes["Perceive"] == ("Perceive\\nselector", "octagon")
    assert shapes["Attempt"] == ("Attempt\\nsequence (memory)", "box")
    assert shapes["Retry"][1] == "hexagon"
    assert shapes["IsLocked"] == ("IsLocked\\ncondition", "ellipse")
    assert shapes["Stop"] == ("Stop\\naction: Command", "box")
    assert shapes["Act"][1] == "parallelogram"


def test_node_kinds() -> None:
    inv = py_trees.decorators.Inverter("Not", child=py_trees.behaviours.Success("S"))
    assert node_kind(inv) == "decorator" and node_kind(inv.decorated) == "action"
    assert node_kind(py_trees.composites.Parallel("P", policy=py_trees.common.ParallelPolicy.SuccessOnAll())) \
        == "parallel"


@pytest.mark.skipif(not HAS_DOT, reason="graphviz's dot is not installed")
def test_svg_and_png_are_drawn_by_graphviz(tmp_path) -> None:
    svg, png = tmp_path / "tree.svg", tmp_path / "sub" / "tree.png"
    assert main(["tree", "--format", "svg", "--out", str(svg)]) == 0
    text = svg.read_text()
    assert "<svg" in text and ">VerifyTrack<" in text and ">GoToLastKnown<" in text
    assert main(["tree", "--format", "png", "--out", str(png)]) == 0
    img = cv2.imread(str(png))
    assert img is not None and img.shape[1] > 800 and img.shape[0] > 300
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 6, "coloured nodes, not a blank page"


def test_without_graphviz_svg_is_refused_with_the_fix(tmp_path, monkeypatch, capsys) -> None:
    monkeypatch.setenv("PATH", str(tmp_path))  # a PATH with no dot on it
    out = tmp_path / "tree.svg"
    assert main(["tree", "--format", "svg", "--out", str(out)]) == 2
    assert NO_DOT in capsys.readouterr().err
    assert "apt-get install graphviz" in NO_DOT and not out.exists()
    assert main(["tree", "--format", "dot"]) == 0, "the source needs no graphviz"


def test_png_needs_an_output_file_and_a_bad_config_is_refused(tmp_path, capsys) -> None:
    assert main(["tree", "--format", "png"]) == 2
    assert "--out" in capsys.readouterr().err
    cfg = tmp_path / "m.toml"
    cfg.write_text("[follow]\nstandof_m = 2\n")
    assert main(["tree", "--config", str(cfg)]) == 2
    assert "did you mean 'standoff_m'" in capsys.readouterr().err
