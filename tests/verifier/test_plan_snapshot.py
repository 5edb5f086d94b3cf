"""Every example and golden mission compiles to the stored plan (tests/plan_snapshot.py).

A refactor leaves plans byte-identical; a change meant to alter plans regenerates the snapshot
with `python -m tests.plan_snapshot --write` and says why in its commit."""

import json

import pytest

from tests.plan_snapshot import SEEDS, SNAPSHOT, entry, key, missions

STORED = json.loads(SNAPSHOT.read_text())
CASES = [(p, s) for p in missions() for s in SEEDS]


def _param(path, seed):
    marks = () if seed == 7 else (pytest.mark.slow,)
    return pytest.param(path, seed, id=key(path, seed), marks=marks)


@pytest.mark.parametrize(("path", "seed"), [_param(p, s) for p, s in CASES])
def test_plan_matches_the_snapshot(path, seed, kb):
    assert entry(path, seed, kb) == STORED[key(path, seed)]


def test_the_snapshot_covers_every_mission_on_five_scenes():
    assert len(SEEDS) >= 5
    assert set(STORED) == {key(p, s) for p, s in CASES}
