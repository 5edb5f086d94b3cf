"""The cached LALR tables (dsl.parser._build_lark) parse exactly as freshly built ones, and a
missing, corrupt or read-only cache only means building them again (issue 17)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from dsl import parser as P

ROOT = Path(__file__).resolve().parent.parent.parent
TEXTS = [p.read_text() for p in sorted((ROOT / "examples").glob("*.crf"))] + [
    p.read_text() for p in sorted((ROOT / "tests" / "data" / "missions").glob("*.crf"))
]
TEXTS += ['mission "x"\nfleet { UAV1 as searcher }\ntask t by UAV1 { takeoff 10 }', "", "}{"]


def _fresh(monkeypatch, cache: Path) -> P._Parser:
    monkeypatch.setenv("CRF_CACHE_DIR", str(cache))
    monkeypatch.delenv("CRF_NO_CACHE", raising=False)
    return P._Parser()


def _results(parser: P._Parser) -> list:
    out = []
    for text in TEXTS:
        r = parser.parse(text, "m.crf")
        out.append((r.program, r.diagnostics))
    return out


def test_cached_tables_parse_identically(monkeypatch, tmp_path):
    monkeypatch.setenv("CRF_NO_CACHE", "1")
    built = P._Parser()
    first = _fresh(monkeypatch, tmp_path)  # builds and writes the cache
    assert list(tmp_path.glob("mission-lalr-*.pickle"))
    loaded = _fresh(monkeypatch, tmp_path)  # loads it
    expected = _results(built)
    assert _results(first) == expected
    assert _results(loaded) == expected
    assert any(diags for _, diags in expected) and any(prog for prog, _ in expected)


def test_corrupt_cache_is_rebuilt(monkeypatch, tmp_path):
    _fresh(monkeypatch, tmp_path)
    (path,) = tmp_path.glob("mission-lalr-*.pickle")
    path.write_bytes(b"not a pickle")
    parser = _fresh(monkeypatch, tmp_path)
    assert parser.parse(TEXTS[0], "m.crf").ok
    assert path.read_bytes() != b"not a pickle"


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes through read-only modes")
def test_read_only_cache_dir(monkeypatch, tmp_path):
    tmp_path.chmod(0o500)
    try:
        parser = _fresh(monkeypatch, tmp_path / "crf")
        assert parser.parse(TEXTS[0], "m.crf").ok
    finally:
        tmp_path.chmod(0o700)


def test_unwritable_cache_path(monkeypatch, tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("")  # a file where the directory should be: mkdir fails even for root
    parser = _fresh(monkeypatch, blocker / "crf")
    assert parser.parse(TEXTS[0], "m.crf").ok
