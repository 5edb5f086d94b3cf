"""In-flight refinement, one UAV's path: split a track at the current time, cut its future into
pieces (rest-to-rest motion runs and hovers) and find the segments that conflict with what is
known now. The conflicting runs are re-routed by verifier.inflight.reroute and re-timed by
verifier.inflight.retime."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from knowledge_base.geometry import Circle
from verifier.geometry.exact import closest_approach, segment_clear
from verifier.geometry.keepout import wind_disc
from verifier.plan import UavTrack, Waypoint

_LEVEL_EPS_M = 1e-6
UNMAPPED_M = 10.0  # a low leg keeps at least this far outside the disc a mapping scan went around


class RefineError(ValueError):
    """A refinement that cannot be made: the reason, in words, for the log and the trace."""


@dataclass
class Piece:
    """Consecutive segments of one kind: a motion run (flown rest to rest) or a hover.
    `wps` are the waypoints starting each segment; `end_p` is where the piece ends."""

    wps: list[Waypoint]
    end_p: tuple[float, float, float]
    old_t1: float
    hover: bool
    changed: bool = False
    notes: list[str] = field(default_factory=list)
    grown_s: float = 0.0  # how much longer than in the confirmed plan (re-routed, re-timed)

    @property
    def old_t0(self) -> float:
        return self.wps[0].t_s

    @property
    def duration_s(self) -> float:
        return self.old_t1 - self.wps[0].t_s

    @property
    def head(self) -> Waypoint:
        return self.wps[0]


@dataclass(frozen=True)
class Hazards:
    """What a future segment must now keep clear of: the newly known obstacle solids (with their
    footprints) and the wind zones announced by now."""

    solids: list  # [(obstacle id, Solid, footprint Region)]
    winds: list  # WindZone
    clearance_m: float  # 3-D, from the solid (rule + airframe + tracking margin)
    clear_2d_m: float  # horizontal distance kept from a new footprint wherever it matters
    wind_margin_m: float  # added to a zone's radius (rule margin + tracking margin)
    low_m: float = 0.0  # below this (safe transit + tracking margin) legs need mapped ground ...
    map_alts_m: tuple = ()  # ... and mapping at these altitudes skips the zones' discs there
    unmapped_m: dict = field(default_factory=dict)  # zone id -> how far past (UNMAPPED_M)
    gaps: dict = field(default_factory=dict)  # zone id -> ((x, y), r): unmapped ground (gaps.py)
    # zone id -> the ground the refined mapping tracks leave unmapped beside it
    # (unmapped_ground.UnmappedGround); None: not known, the mapping discs stand in for it
    unmapped: dict | None = None

    def unmapped_keepouts(self, zone, z_m: float, extra_m: float = 0.0) -> list:
        """Below low_m, what low legs keep off beside the zone: discs round the ground a cut
        scan left unmapped (gap discs) and the patches the refined mapping leaves unmapped."""
        if z_m >= self.low_m:
            return []
        out = [Circle(c, r + extra_m) for c, r in self.gaps.get(zone.id, ())]
        ground = (self.unmapped or {}).get(zone.id)
        if ground is not None:
            out += ground.keepouts(wind_disc(zone, z_m, self.wind_margin_m), extra_m)
        return out

    def disc(self, zone, z_m: float, extra_m: float = 0.0):
        """The zone's keep-out disc at z_m; below low_m also its disc at every mapping altitude
        (the ground there was not mapped) grown by its ring, where the unmapped ground beside it
        is not known or where the gap rounds widened its ring (gaps.py): the largest of them."""
        discs = [wind_disc(zone, z_m, self.wind_margin_m + extra_m)]
        ring = self.unmapped is None or zone.id in self.unmapped_m
        if z_m < self.low_m and ring:  # the unmapped ground reaches a little past the mapping disc
            past = self.unmapped_m.get(zone.id, UNMAPPED_M)
            discs += [wind_disc(zone, a, self.wind_margin_m + extra_m + past)
                      for a in self.map_alts_m]  # fmt: skip
        discs = [d for d in discs if d is not None]
        return max(discs, key=lambda d: d.radius) if discs else None


def split_at(track: UavTrack, t_now: float) -> tuple[list[Waypoint], list[Waypoint], float]:
    """(past, future, speed at t_now): past ends and future starts with the waypoint at t_now
    (interpolated inside the segment in progress, which it splits)."""
    wps = list(track.waypoints)
    if t_now >= wps[-1].t_s:
        return wps, [wps[-1]], 0.0
    k = max(0, int(np.searchsorted([w.t_s for w in wps], t_now, side="right")) - 1)
    a, b = wps[k], wps[k + 1]
    if abs(a.t_s - t_now) < 1e-9 or t_now < a.t_s:
        # at a waypoint: moving on only if it lies inside a motion run
        same_run = k > 0 and _key(wps[k - 1]) == _key(a)
        return wps[: k + 1], wps[k:], _speed(wps[k - 1], a) if same_run else 0.0
    speed = _speed(a, b)
    s = (t_now - a.t_s) / (b.t_s - a.t_s)
    p = tuple(round(a.p[i] + s * (b.p[i] - a.p[i]), 3) + 0.0 for i in range(3))
    mid = replace(a, t_s=round(t_now, 3), p=p)
    return wps[: k + 1] + [mid], [mid] + wps[k + 1 :], speed


def velocity_at(track: UavTrack, t_s: float) -> tuple[float, float, float]:
    """The track's velocity on the segment flown at t_s (at rest outside it)."""
    wps = track.waypoints
    for a, b in zip(wps, wps[1:], strict=False):
        if a.t_s <= t_s < b.t_s:
            dt = b.t_s - a.t_s
            return ((b.p[0] - a.p[0]) / dt, (b.p[1] - a.p[1]) / dt, (b.p[2] - a.p[2]) / dt)
    return (0.0, 0.0, 0.0)


def _speed(a: Waypoint, b: Waypoint) -> float:
    dt = b.t_s - a.t_s
    return 0.0 if dt <= 0 else math.dist(a.p, b.p) / dt


def _key(w: Waypoint) -> tuple:
    return (w.task, w.action, w.span, w.sensor)


def pieces_of(future: list[Waypoint]) -> list[Piece]:
    """Group the future's segments: same (task, action, span, sensor) and the same kind (hover
    or motion) make one piece, which the lowering flew rest to rest."""
    out: list[Piece] = []
    for a, b in zip(future, future[1:], strict=False):
        hover = math.dist(a.p, b.p) < 1e-9
        last = out[-1] if out else None
        if last is not None and last.hover == hover and _key(last.head) == _key(a):
            last.wps.append(a)
            last.end_p, last.old_t1 = b.p, b.t_s
        else:
            out.append(Piece([a], b.p, b.t_s, hover))
    return out


# --- conflicts -------------------------------------------------------------------------------


def is_level(a, b) -> bool:
    return abs(a[2] - b[2]) < _LEVEL_EPS_M and a[2] > _LEVEL_EPS_M


def live_winds(hz: Hazards, t_end_s: float) -> list:
    return [w for w in hz.winds if t_end_s > w.active_s]


def conflicts(hz: Hazards, a, b, t_end_s: float) -> list[str]:
    """What the segment a -> b (ending at t_end_s) now violates: obstacle and wind-zone ids.
    Level segments are tested in 2-D against the footprints (every new solid tall enough to
    matter at that altitude) and the zones' discs; climbs and descents exactly in 3-D."""
    out = []
    if is_level(a, b):
        z = a[2]
        for oid, solid, fp in hz.solids:
            if solid.height_m + hz.clearance_m > z and (
                fp.segment_distance(a[:2], b[:2]) < hz.clear_2d_m
            ):
                out.append(oid)
        for w in live_winds(hz, t_end_s):
            discs = [hz.disc(w, z), *hz.unmapped_keepouts(w, z)]
            if any(d is not None and d.segment_distance(a[:2], b[:2]) <= 1e-9 for d in discs):
                out.append(w.id)
        return out
    for oid, solid, _fp in hz.solids:
        if not segment_clear(a, b, solid, hz.clearance_m):
            out.append(oid)
    for w in live_winds(hz, t_end_s):
        c = np.asarray(w.center, dtype=float)
        d0 = np.asarray(a, dtype=float)[None, :] - c
        dd = (np.asarray(b, dtype=float) - np.asarray(a, dtype=float))[None, :]
        if float(closest_approach(d0, dd)[0][0]) < w.radius_m + hz.wind_margin_m:
            out.append(w.id)
    return out


def piece_conflicts(hz: Hazards, piece: Piece) -> list[str]:
    """Every hazard id some segment of a motion piece now violates (empty: piece is fine)."""
    pts = [w.p for w in piece.wps] + [piece.end_p]
    times = [w.t_s for w in piece.wps[1:]] + [piece.old_t1]
    found: list[str] = []
    for a, b, t1 in zip(pts, pts[1:], times, strict=False):
        found += [h for h in conflicts(hz, a, b, t1) if h not in found]
    return found


def move_start(pts: list, old, new_xy) -> list:
    """`pts` with its leading points above `old` (its start, and a climb or descent there)
    moved to new_xy at their own heights."""
    out, k = list(pts), 0
    while k < len(out) and math.dist(out[k][:2], old[:2]) < 1e-9:
        out[k] = (float(new_xy[0]), float(new_xy[1]), out[k][2])
        k += 1
    return out


def path_length(pts) -> float:
    return sum(math.dist(a, b) for a, b in zip(pts, pts[1:], strict=False))
