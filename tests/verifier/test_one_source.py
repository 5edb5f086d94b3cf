"""One source for shared geometry and constants (issue 13): the planar distance primitives are
defined only in knowledge_base.distance, and the airborne threshold only in verifier.plan."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = ("knowledge_base", "verifier", "runtime", "crf_compiler", "dsl")
PRIMITIVES = {
    "point_segment_distance",
    "point_segment_distance_2d",
    "segments_intersect",
    "segments_intersect_2d",
    "segment_segment_distance",
    "segment_segment_distance_2d",
    "closest_point",
    "_closest_on_segment",
    "_point_segment_distance",
}


def _modules():
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            yield path.relative_to(ROOT).as_posix(), ast.parse(path.read_text())


def test_distance_primitives_are_defined_once():
    where = {
        f"{rel}:{node.name}"
        for rel, tree in _modules()
        for node in ast.walk(tree)
        if isinstance(node, ast.FunctionDef) and node.name in PRIMITIVES
    }
    assert all(w.startswith("knowledge_base/distance.py:") for w in where), sorted(where)


def test_airborne_threshold_is_defined_once():
    where = [
        rel
        for rel, tree in _modules()
        for node in tree.body
        if isinstance(node, ast.Assign)
        and any(isinstance(t, ast.Name) and t.id == "AIRBORNE_M" for t in node.targets)
    ]
    assert where == ["verifier/plan.py"]
