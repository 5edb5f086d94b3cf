"""In-flight refinement, re-timing: a re-routed piece timed again (time_polyline) only in
windows around its changes, chained into the old timing at their ends; the whole piece when
that cannot be done."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from verifier.inflight.path import Piece, RefineError, path_length
from verifier.lowering.kinematics import KinematicsError, time_polyline
from verifier.plan import Waypoint

_LEAD_M = 40.0  # re-timed windows reach this far (path length) before and after a change


def _same_edge(u: Waypoint, w: Waypoint) -> bool:
    return (u.sensor, u.task, u.action, u.span, u.provisional) == (
        w.sensor, w.task, w.action, w.span, w.provisional)  # fmt: skip


def _straight(a, b, c) -> bool:
    u, v = np.subtract(b, a), np.subtract(c, b)
    nu, nv = float(np.linalg.norm(u)), float(np.linalg.norm(v))
    return nu > 0 and nv > 0 and float(u @ v) / (nu * nv) > 1 - 1e-9


def drop_collinear(pts: list, attrs: list[Waypoint]) -> tuple[list, list[Waypoint]]:
    """Remove the points inside straight runs of like edges (the old timing's ramp breaks), so
    that the new timing sees the geometry the lowering timed."""
    out_p, out_a = [pts[0]], []
    for k in range(1, len(pts)):
        out_p.append(pts[k])
        out_a.append(attrs[k - 1])
        if (len(out_p) >= 3 and _same_edge(out_a[-2], out_a[-1])
                and _straight(out_p[-3], out_p[-2], out_p[-1])):  # fmt: skip
            del out_p[-2]
            del out_a[-1]
    return out_p, out_a


def _tags(old: list, new: list) -> list[int | None]:
    """For each new point, the index of the same original point (None: a new point)."""
    out: list[int | None] = []
    at = 0
    for q in new:
        k = next((k for k in range(at, len(old)) if old[k] == q), None)
        out.append(k)
        if k is not None:
            at = k + 1
    return out


def _windows(pts: list, tags: list) -> list[tuple[int, int]]:
    """Index ranges [lo, hi] of the new polyline to re-time: every run of new points, widened
    to original points at least _LEAD_M of path away (merged where they meet)."""
    n, out = len(pts), []
    changed = [t is None or (k > 0 and tags[k - 1] is not None and t != tags[k - 1] + 1)
               for k, t in enumerate(tags)]  # fmt: skip
    k = 0
    while k < n:
        if not changed[k]:
            k += 1
            continue
        j = k
        while j + 1 < n and changed[j + 1]:
            j += 1
        lo, hi = max(0, k - 1), min(n - 1, j + 1)
        while lo > 0 and (tags[lo] is None or path_length(pts[lo : k + 1]) < _LEAD_M):
            lo -= 1
        while hi < n - 1 and (tags[hi] is None or path_length(pts[j : hi + 1]) < _LEAD_M):
            hi += 1
        if out and lo <= out[-1][1]:
            lo = out.pop()[0]
        out.append((lo, hi))
        k = j + 1
    return out


def retime_local(piece: Piece, pts: list, attrs: list[Waypoint], v0: float, flimits,
                 speed_mps) -> Piece:  # fmt: skip
    """Re-time only the windows around the changes, chained into the old timing at their ends
    (the old speeds there); the rest keeps its old timing, shifted by the delays before it."""
    old = [w.p for w in piece.wps] + [piece.end_p]
    old_t = [w.t_s for w in piece.wps] + [piece.old_t1]
    tags = _tags(old, pts)
    if tags[0] != 0 or tags[-1] != len(old) - 1:
        return retime(piece, pts, attrs, piece.old_t0, v0, flimits, speed_mps)

    def speed(k: int) -> float:  # old speed of segment k (k -> k + 1)
        if k < 0 or k >= len(old) - 1:
            return 0.0
        dt = old_t[k + 1] - old_t[k]
        return 0.0 if dt <= 0 else math.dist(old[k], old[k + 1]) / dt

    wps: list[Waypoint] = []
    shift, at = 0.0, 0
    for lo, hi in _windows(pts, tags):
        for k in range(at, lo):  # unchanged: old times, shifted
            wps.append(replace(attrs[k], t_s=round(old_t[tags[k]] + shift, 3), p=pts[k]))
        t0 = round(old_t[tags[lo]] + shift, 3)
        v_in = v0 if tags[lo] == 0 else speed(tags[lo])
        sub_p, sub_a = drop_collinear(pts[lo : hi + 1], attrs[lo:hi])
        try:
            timed, edges = time_polyline(sub_p, t0_s=t0, v_start=v_in, limits=flimits,
                                         v_end=speed(tags[hi]), speed_mps=speed_mps,
                                         with_edges=True)  # fmt: skip
        except KinematicsError:
            return retime(piece, pts, attrs, piece.old_t0, v0, flimits, speed_mps)
        wps += [replace(sub_a[e], t_s=t, p=p) for (t, p), e in zip(timed[:-1], edges, strict=True)]
        shift = timed[-1][0] - old_t[tags[hi]]
        at = hi
    for k in range(at, len(pts) - 1):
        wps.append(replace(attrs[k], t_s=round(old_t[tags[k]] + shift, 3), p=pts[k]))
    wps[0] = replace(piece.head, t_s=wps[0].t_s, p=wps[0].p)
    end_t = round(piece.old_t1 + shift, 3)
    return _grown(piece, Piece(wps, piece.end_p, end_t, False, True, piece.notes))


def retime(piece: Piece, pts: list, attrs: list[Waypoint], t0_s: float, v0: float,
           flimits, speed_mps) -> Piece:  # fmt: skip
    """The piece flown along `pts` from t0_s (moving at v0 along the first edge), to rest."""
    pts, attrs = drop_collinear(pts, attrs)
    try:
        timed, edges = time_polyline(pts, t0_s=t0_s, v_start=v0, limits=flimits,
                                     speed_mps=speed_mps, with_edges=True)  # fmt: skip
    except KinematicsError as exc:
        raise RefineError(f"cannot time the refined leg: {exc}") from None
    if len(timed) < 2:
        raise RefineError("the refined leg has no length")
    wps = [replace(attrs[e], t_s=t, p=p) for (t, p), e in zip(timed[:-1], edges, strict=True)]
    wps[0] = replace(piece.head, t_s=timed[0][0], p=timed[0][1])
    return _grown(piece, Piece(wps, timed[-1][1], timed[-1][0], False, True, piece.notes))


def _grown(old: Piece, new: Piece) -> Piece:
    """`new`, knowing how much longer than the confirmed plan it flies (in_step's delays)."""
    new.grown_s = old.grown_s + new.duration_s - old.duration_s
    return new
