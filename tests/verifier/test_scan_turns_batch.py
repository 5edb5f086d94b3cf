"""Scan turns laid out together (scan_turns.smooth_turns, what the lawnmower uses) are the turns
laid out one at a time: the same shapes, the same floats, also where a tight fence makes the
fastest shapes fail and the search goes past the first chunk of key-point tests."""

from __future__ import annotations

import numpy as np

from knowledge_base.geometry import Circle
from verifier.lowering import scan_turns

FENCE = Circle((0.0, 0.0), 320.0)


def _inside(pts: np.ndarray) -> np.ndarray:
    return FENCE.contains_array(pts[:, 0], pts[:, 1])


def _turns(rng, n: int) -> list:
    out = []
    for _ in range(n):
        y = float(rng.uniform(-300, 300))
        reach = float(np.sqrt(max(320.0**2 - y * y, 1.0)))
        x = reach - float(rng.uniform(0.0, 40.0))  # lane ends near the fence: tight turns
        h = float(rng.choice([20.0, 45.0, 60.0, rng.uniform(0.5, 90.0)]))
        x2 = x + float(rng.uniform(-30.0, 30.0))
        direction = 1.0
        if rng.random() < 0.5:
            x, x2, direction = -x, -x2, -1.0
        out.append(((x, y), (x2, y + h if rng.random() < 0.5 else y - h), direction))
    out.append(((0.0, 0.0), (10.0, 0.0), 1.0))  # lanes at the same y: a straight connector
    return out


def test_turns_together_equal_turns_one_by_one():
    rng = np.random.default_rng(23)
    turns = _turns(rng, 60)
    together = scan_turns.smooth_turns(turns, _inside)
    alone = [scan_turns.smooth_turn(a, b, d, _inside) for a, b, d in turns]
    assert together == alone
    assert sum(len(t) == 1 for t in together) >= 2  # some fall back to the straight connector
    shapes = [len(t) for t in together]
    assert max(shapes) > 5  # and most are curves
