"""In-flight refinement, a relay track re-made while other UAVs climb or come down through its
altitude (nine, scene 6: relay UAV3 re-made at 80 m flew over relay UAV9's pad as UAV9 came
down through 80 m, 0.4 m apart, CRF-E302). The relay solver keeps only regions apart, not
moving UAVs, so the columns where another UAV crosses the relay's altitude within its window
are given to it as avoided discs; the check still proves the separation everywhere."""

from __future__ import annotations

import math

from knowledge_base.geometry import Circle
from verifier.checks.separation import separation_limit_m

COLUMN_R_M = 0.5  # the disc standing for a vertical column (the margin does the keeping out)
# kept beyond the separation limit (the relay's track is checked, not solved, exactly)
SLACK_M = 1.0


def crossing_columns(others: dict, uav: str, altitude_m: float, t0_s: float, t1_s: float,
                     rules) -> list[tuple[Circle, float]]:  # fmt: skip
    """(disc, margin) for every place another UAV's climb or descent in [t0_s, t1_s] passes
    within the separation limit of `altitude_m` (its horizontal drift there taken in)."""
    limit = separation_limit_m(rules)
    out: list[tuple[Circle, float]] = []
    seen: set = set()
    for other, wps in others.items():
        if other == uav:
            continue
        for a, b in zip(wps, wps[1:], strict=False):
            if b.t_s < t0_s or a.t_s > t1_s or abs(b.p[2] - a.p[2]) < 1e-6:
                continue
            lo, hi = sorted((a.p[2], b.p[2]))
            if hi < altitude_m - limit or lo > altitude_m + limit:
                continue
            drift = math.dist(a.p[:2], b.p[:2])  # a climb along a leg: the disc covers it
            c = (round((a.p[0] + b.p[0]) / 2, 3), round((a.p[1] + b.p[1]) / 2, 3))
            key = (c, round(drift, 3))
            if key not in seen:
                seen.add(key)
                out.append((Circle(c, COLUMN_R_M + drift / 2), limit + SLACK_M))
    return out
