"""Golden mission files with inline expectations: `# E: CODE` (or W:, U:) on the line where
the diagnostic must be reported. A `# scene: seed N` line verifies against generated scene N."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from knowledge_base.generator import generate_scene
from tests.support.paths import DATA
from verifier import verify

MISSIONS = DATA / "missions"
EXPECT = re.compile(r"\b([EWU]): (CRF-[EWU]\d{3})")
SCENE = re.compile(r"#\s*scene:\s*seed\s+(\d+)")


def expectations(text: str) -> set[tuple[int, str]]:
    out = set()
    for n, line in enumerate(text.splitlines(), start=1):
        if "#" in line:
            out |= {(n, code) for _, code in EXPECT.findall(line.split("#", 1)[1])}
    return out


@pytest.mark.parametrize("path", sorted(MISSIONS.glob("*.crf")), ids=lambda p: p.stem)
def test_golden_mission(path: Path, kb) -> None:
    text = path.read_text()
    m = SCENE.search(text)
    scene = generate_scene(int(m.group(1))) if m else None
    v = verify(text, path.name, scene, kb)
    got = {
        (d.span.line, d.code) for d in v.diagnostics if d.severity != "info" and d.span is not None
    }
    unplaced = [d for d in v.diagnostics if d.span is None and d.severity != "info"]
    assert got == expectations(text), "\n".join(d.message for d in v.diagnostics)
    assert not unplaced, [d.message for d in unplaced]
    for d in v.diagnostics:
        assert d.span.file == path.name and d.span.line >= 1 and d.span.column >= 1
