"""The checks' shared input: plan, rules, scene and KB, with per-UAV arrays and merged breakpoints."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property
from itertools import accumulate, chain
from operator import attrgetter
from typing import Any

import numpy as np

from dsl.span import Span
from verifier.plan import Plan, UavTrack, Waypoint
from verifier.resolution.rules import Rules

try:  # np.interp on real floats is this call (its wrapper only checks for complex values)
    from numpy._core.multiarray import interp as _interp
except ImportError:  # another numpy layout: the wrapper itself
    _interp = np.interp

AIRBORNE_EPS_M = 1e-6  # z above this is airborne (plans are rounded to 1 mm)
_T_S, _P = attrgetter("t_s"), attrgetter("p")


@dataclass(frozen=True)
class TrackArrays:
    """One UAV's waypoints as arrays: times (N,), positions (N, 3)."""

    uav: str
    track: UavTrack
    t: np.ndarray
    p: np.ndarray

    @classmethod
    def of(cls, track: UavTrack) -> TrackArrays:
        """The plain conversion of one track (Context.build converts the whole plan at once)."""
        wps, n = track.waypoints, len(track.waypoints)
        # fromiter over the attributes: the same floats as np.array of the lists, faster
        t = np.fromiter(map(_T_S, wps), float, n)
        p = np.fromiter(chain.from_iterable(map(_P, wps)), float, 3 * n).reshape(-1, 3)
        return cls(track.uav, track, t, p)

    def at(self, times: np.ndarray) -> np.ndarray:
        """Positions (M, 3) at the given times (resting before the first and after the last)."""
        # np.interp into contiguous rows, then one transposing copy: cheaper than writing
        # each coordinate into a strided column (the same floats either way)
        out = np.empty((3, len(times)))
        for i in range(3):
            out[i] = np.interp(times, self.t, self.p[:, i])
        return out.T.copy()

    def segment_index(self, t_s: float) -> int:
        """Index k of the segment (waypoints[k], waypoints[k+1]) flown at t_s (clamped)."""
        n = len(self.t)
        if n < 2:
            return 0
        k = int(np.searchsorted(self.t, t_s, side="right")) - 1
        return min(max(k, 0), n - 2)

    def waypoint_at(self, t_s: float) -> Waypoint:
        """The waypoint that starts the segment flown at t_s (its span, task, action)."""
        return self.track.waypoints[self.segment_index(t_s)]

    def span_at(self, t_s: float) -> Span | None:
        """Span of the action flown at t_s (the nearest earlier one with a span)."""
        k = self.segment_index(t_s)
        wps = self.track.waypoints
        for j in range(k, -1, -1):
            if wps[j].span is not None:
                return wps[j].span
        return None

    @property
    def has_provisional(self) -> bool:
        return any(w.provisional for w in self.track.waypoints[:-1])


@dataclass
class Context:
    """What every check reads. Build with `Context.build`."""

    plan: Plan
    rules: Rules
    scene: Any
    kb: Any = None
    mapped: Any = None  # verifier.geometry.raster.MappedRaster
    tracks: dict[str, TrackArrays] = field(default_factory=dict)
    breakpoints: np.ndarray = field(default_factory=lambda: np.zeros(0))
    now_s: float = 0.0  # what is known: wind zones alerted by now_s (0: before flight)
    coverage: list = field(default_factory=list)  # CoverageResult per cover rule (cover check)

    @classmethod
    def build(
        cls,
        plan: Plan,
        rules: Rules,
        scene: Any,
        kb: Any = None,
        mapped: Any = None,
        now_s: float = 0.0,
    ) -> Context:
        """Arrays per UAV (views of the whole plan's, PlanArrays) and the merged breakpoints of
        every UAV's waypoint times."""
        arrays = PlanArrays.of([plan.uavs[u] for u in sorted(plan.uavs) if plan.uavs[u].waypoints])
        tracks = {a.uav: a for a in arrays.track_arrays()}
        bps = sorted_unique(arrays.t)
        ctx = cls(plan, rules, scene, kb, mapped, tracks, bps, now_s)
        ctx.__dict__["plan_arrays"] = arrays  # the cached_property, filled at once
        return ctx

    @cached_property
    def plan_arrays(self) -> PlanArrays:
        """Every UAV's waypoints one after another (a Context made without `build`)."""
        return PlanArrays.stack(list(self.tracks.values()))

    @cached_property
    def base_xy(self) -> np.ndarray:
        """The base station's ground position."""
        base = getattr(self.scene, "base", (0.0, 0.0, 0.0)) if self.scene is not None else (0, 0, 0)
        return np.array([float(base[0]), float(base[1])])

    @cached_property
    def base_xyz(self) -> np.ndarray:
        base = getattr(self.scene, "base", (0.0, 0.0, 0.0)) if self.scene is not None else (0, 0, 0)
        return np.array([float(base[0]), float(base[1]), float(base[2])])

    def pair_timeline(self, a: str, b: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Union of two UAVs' waypoint times and both positions there: both move linearly
        between consecutive times, so pair distances are exact quadratics per interval."""
        ta, tb = self.tracks[a], self.tracks[b]
        if self.own_pair_union(a, b):
            t = np.union1d(ta.t, tb.t)
            return t, ta.at(t), tb.at(t)
        m = self.pair_mask(a, b)
        return self.breakpoints[m], self.at_breakpoints(a)[m], self.at_breakpoints(b)[m]

    def own_pair_union(self, a: str, b: str) -> bool:
        """Many UAVs: the pair's own union of times is far shorter than the merged timeline."""
        return len(self.breakpoints) > 2 * (len(self.tracks[a].t) + len(self.tracks[b].t))

    def pair_mask(self, a: str, b: str) -> np.ndarray:
        """Which merged breakpoints are waypoint times of a or b (their union's members)."""
        return self.members[self._uav_index[a]] | self.members[self._uav_index[b]]

    @cached_property
    def members(self) -> np.ndarray:
        """(U, N) in tracks order: whether each merged breakpoint is a waypoint time of the UAV."""
        m = np.zeros((len(self.tracks), len(self.breakpoints)), dtype=bool)
        for i, u in enumerate(self.tracks):
            m[i, self.breakpoint_index(u)] = True
        return m

    def breakpoint_index(self, uav: str) -> np.ndarray:
        """Where the UAV's waypoint times sit in the merged breakpoints (each is one of them)."""
        key = ("index", uav)
        if key not in self._memo:
            self._memo[key] = self.breakpoints.searchsorted(self.tracks[uav].t)
        return self._memo[key]

    def at_breakpoints(self, uav: str) -> np.ndarray:
        """The UAV's positions (N, 3) at every merged breakpoint, interpolated once (a view of
        `position_rows`). np.interp is elementwise, so any subset equals interpolating at that
        subset alone."""
        return self.position_rows(uav).T

    def position_rows(self, uav: str) -> np.ndarray:
        """at_breakpoints as (3, N): each coordinate's np.interp in a contiguous row (a view
        of all_position_rows, filled UAV by UAV as asked)."""
        key = ("at", uav)
        if key not in self._memo:
            a = self.tracks[uav]
            rows = self._rows_buffer[self._uav_index[uav]]
            for i in range(3):
                rows[i] = _interp(self.breakpoints, a.t, a.p[:, i], None, None)
            self._memo[key] = rows
        return self._memo[key]

    def all_position_rows(self) -> np.ndarray:
        """(U, 3, N) in tracks order: position_rows of every UAV, one array."""
        for u in self.tracks:
            self.position_rows(u)
        return self._rows_buffer

    @cached_property
    def _rows_buffer(self) -> np.ndarray:
        # np.empty leaves the pages of UAVs never asked for untouched
        return np.empty((len(self.tracks), 3, len(self.breakpoints)))

    @cached_property
    def _uav_index(self) -> dict[str, int]:
        return {u: i for i, u in enumerate(self.tracks)}

    @cached_property
    def _memo(self) -> dict:
        return {}

    def segments(self, uav: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(t0, t1, p0, p1) arrays of one UAV's segments."""
        a = self.tracks[uav]
        return a.t[:-1], a.t[1:], a.p[:-1], a.p[1:]


@dataclass(frozen=True)
class PlanArrays:
    """Every UAV's waypoints one after another, in tracks order: times (N,), positions (N, 3).
    Segment k joins waypoints k and k + 1 unless k is the last waypoint of a UAV: `real` (N - 1,)
    says which are segments, `owner` (N - 1,) whose (index in `names`)."""

    names: tuple[str, ...]
    tracks: tuple[UavTrack, ...]
    starts: tuple[int, ...]  # where each UAV's waypoints begin; len(t) closes the last
    t: np.ndarray
    p: np.ndarray

    @classmethod
    def of(cls, tracks: list[UavTrack]) -> PlanArrays:
        """One conversion of the whole plan (the same floats as TrackArrays.of), so that
        numpy is called twice, not twice per UAV."""
        sizes = [len(tr.waypoints) for tr in tracks]
        n = sum(sizes)
        # streamed, not listed first: when the plan is not in the caches, a list of every
        # waypoint costs as much again
        t = np.fromiter(map(_T_S, chain.from_iterable(tr.waypoints for tr in tracks)), float, n)
        points = chain.from_iterable(map(_P, chain.from_iterable(tr.waypoints for tr in tracks)))
        p = np.fromiter(points, float, 3 * n).reshape(n, 3)
        starts = tuple(accumulate(sizes[:-1], initial=0))
        return cls(tuple(tr.uav for tr in tracks), tuple(tracks), starts, t, p)

    @classmethod
    def stack(cls, arrays: list[TrackArrays]) -> PlanArrays:
        """The same from per-UAV arrays already made."""
        n = [len(a.t) for a in arrays]
        t = np.concatenate([a.t for a in arrays]) if arrays else np.zeros(0)
        p = np.concatenate([a.p for a in arrays]) if arrays else np.zeros((0, 3))
        starts = tuple(int(k) for k in np.cumsum([0, *n])[:-1])
        return cls(tuple(a.uav for a in arrays), tuple(a.track for a in arrays), starts, t, p)

    def track_arrays(self) -> list[TrackArrays]:
        """Each UAV's TrackArrays: views of these arrays."""
        ends = (*self.starts[1:], len(self.t))
        return [
            TrackArrays(u, tr, self.t[a:b], self.p[a:b])
            for u, tr, a, b in zip(self.names, self.tracks, self.starts, ends, strict=True)
        ]

    @cached_property
    def real(self) -> np.ndarray:
        real = np.ones(max(len(self.t) - 1, 0), dtype=bool)
        for s in self.starts[1:]:  # a UAV's last waypoint to the next's first
            real[s - 1] = False
        return real

    @cached_property
    def owner(self) -> np.ndarray:
        owner = np.zeros(max(len(self.t) - 1, 0), dtype=np.intp)
        for k, s in enumerate(self.starts[1:], start=1):
            owner[s:] = k
        return owner

    @cached_property
    def columns(self) -> np.ndarray:
        """Positions as (3, N), each coordinate contiguous (cheaper to compare one by one)."""
        return np.ascontiguousarray(self.p.T)

    @cached_property
    def segment_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Per coordinate (3, N - 1): the lower and upper end of every segment; empty (inf,
        -inf) where k joins two UAVs, so that no box test takes it."""
        c = self.columns
        lo, hi = np.minimum(c[:, :-1], c[:, 1:]), np.maximum(c[:, :-1], c[:, 1:])
        for s in self.starts[1:]:  # a few UAVs: plain slices cost less than an index array
            lo[:, s - 1] = np.inf
            hi[:, s - 1] = -np.inf
        return lo, hi


def sorted_unique(x: np.ndarray) -> np.ndarray:
    """np.unique of a float array, without its wrapper: the same sort, the first of each run
    of equal values (np.unique's own steps); with NaNs, np.unique itself (it keeps one)."""
    s = x.copy()  # np.sort's own steps, without its wrapper
    s.sort()
    if len(s) == 0 or s[-1] != s[-1]:
        return np.unique(x) if len(s) else np.zeros(0)
    keep = np.empty(len(s), dtype=bool)
    keep[0] = True
    np.not_equal(s[1:], s[:-1], out=keep[1:])
    return s[keep]


def airborne_on(z0: np.ndarray, z1: np.ndarray) -> np.ndarray:
    """A UAV moving linearly from z0 to z1 is airborne somewhere in the interval (z > 0)."""
    return np.maximum(z0, z1) > AIRBORNE_EPS_M
