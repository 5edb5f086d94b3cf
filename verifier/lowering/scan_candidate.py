"""A scan's candidate path and what every pattern module shares: points, the boundary of a region
as a closed vertex array, and the error a scan that cannot be laid out raises."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

Point = tuple[float, float]
Connector = Callable[[Point, Point], "list[Point] | None"]


class PatternError(ValueError):
    """A scan that cannot be laid out (bad parameters, unsupported region)."""


@dataclass(frozen=True, slots=True)
class ScanCandidate:
    """One way to fly a scan: a 2-D polyline with a kind per segment ("lane", "turn",
    "connector"), in the fixed order the caller should try."""

    pattern: str
    label: str  # e.g. "lawnmower 90 deg, start 2 of 4"
    points: tuple[Point, ...]
    kinds: tuple[str, ...]  # len(points) - 1
    spacing_m: float

    @property
    def start_xy(self) -> Point:
        return self.points[0]

    @property
    def end_xy(self) -> Point:
        return self.points[-1]

    @property
    def length_m(self) -> float:
        pts = np.asarray(self.points)
        return float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()) if len(pts) > 1 else 0.0


def region_boundary(region) -> np.ndarray:
    pts = np.asarray(region.boundary(), dtype=float)
    if len(pts) < 3:
        raise PatternError("region boundary: needs at least 3 points")
    if np.linalg.norm(pts[0] - pts[-1]) > 1e-9:
        pts = np.vstack([pts, pts[:1]])
    return pts


def pt_tuple(pts) -> tuple[Point, ...]:
    return tuple((float(p[0]), float(p[1])) for p in pts)
