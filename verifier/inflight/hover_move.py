"""In-flight refinement, a hover whose point a hazard now covers (an announced wind zone that
goes live over a UAV holding there, a footprint revealed under it): the hover is taken to the
nearest point outside the keep-outs at its height, a short level leg flies it there at the
hover's start, and the hover keeps its end (the leg's time comes out of it). Where that leg
cannot be flown (a zone live before it ends: the UAV would leave it too late), the leg that
brings the UAV to the hover ends at the new point instead (`arrive_outside`). The caller moves
what followed the hover to start from the new point and re-routes it like any other leg."""

from __future__ import annotations

import math
from dataclasses import replace

from knowledge_base.geometry import Circle
from verifier.geometry.keepout import out_of_disc
from verifier.inflight.path import Piece, RefineError, conflicts, move_start
from verifier.inflight.retime import drop_collinear, retime
from verifier.plan import AIRBORNE_M

# the new hover point lies this far outside the keep-out (the router's slack and more)
SLACK_M = 2.0
_RING_STEP_M = 5.0  # farther points tried on rings this far apart ...
_RING_MAX_M = 300.0  # ... out to this far from the hover
_DIRECTIONS = 72


def move_hover(router, piece: Piece, bad: list[str], flimits, speed_mps) -> tuple[Piece, Piece]:
    """(the leg out to the new point, the hover there) for a hover piece conflicting with the
    hazards `bad`; RefineError when no clear point or no clear straight way to it is found."""
    p = piece.end_p
    z, t_end = p[2], piece.old_t1
    q = _nearest_clear(router, p, bad, t_end)
    head = replace(piece.head, action="transit")
    leg = retime(Piece([head], (q[0], q[1], z), piece.old_t0, False), [p, (q[0], q[1], z)],
                 [head], piece.old_t0, 0.0, flimits, speed_mps)  # fmt: skip
    if not router.straight_ok(p[:2], q, z, leg.old_t1):
        raise RefineError(f"the way from its hover at ({p[0]:.0f}, {p[1]:.0f}) to the nearest "
                          f"point outside {', '.join(bad)} is not clear")  # fmt: skip
    leg.notes.append(f"hover moved out of {', '.join(bad)} to ({q[0]:.0f}, {q[1]:.0f})")
    return leg, _hover_at(piece, (q[0], q[1], z), leg.old_t1)


def arrive_outside(router, before: Piece, piece: Piece, bad: list[str], flimits, speed_mps,
                   v0: float = 0.0) -> tuple[Piece, Piece]:  # fmt: skip
    """(the motion piece `before` that brings the UAV to the hover, now ending at the nearest
    point outside the keep-outs; the hover there) for a hover conflicting with `bad` that
    cannot be left in time. The UAV never stops where the zone will be; a climb or descent at
    the old hover point moves with it. The caller checks the new leg like any other (re-routed
    where it now conflicts). RefineError when no clear point is found."""
    p = piece.end_p
    q = _nearest_clear(router, p, bad, piece.old_t1)
    # the old timing's ramp breaks dropped first: the last straight run then ends at q, never
    # past it and back
    pts, attrs = drop_collinear([w.p for w in before.wps] + [before.end_p], list(before.wps))
    if all(math.dist(w[:2], p[:2]) < 1e-9 for w in pts):  # a leg straight up or down to the
        # hover: its start is where the UAV is, which cannot move
        raise RefineError(f"the hover at ({p[0]:.0f}, {p[1]:.0f}) is reached by a climb or "
                          f"descent in place, so its leg cannot end outside {', '.join(bad)}")  # fmt: skip
    pts = move_start(pts[::-1], p, q)[::-1]
    leg = retime(before, pts, attrs, before.old_t0, v0, flimits, speed_mps)
    leg.notes.append(f"ends at ({q[0]:.0f}, {q[1]:.0f}) outside {', '.join(bad)}, where the "
                     "hover after it moved")  # fmt: skip
    return leg, _hover_at(piece, leg.end_p, leg.old_t1)  # where the timed leg ends (to the mm)


def _hover_at(piece: Piece, end, t1: float) -> Piece:
    """The hover moved to `end` from t1 on; it keeps its end, and a way there longer than the
    hover leaves it no length (it is skipped)."""
    wps = [replace(piece.head, t_s=t1, p=end)]
    wps += [replace(w, p=end) for w in piece.wps[1:] if w.t_s > t1]
    return Piece(wps, end, max(piece.old_t1, t1), True, True, [*piece.notes])


def move_column(router, pts: list, k: int, bad: list[str], t_end: float) -> list:
    """`pts` with the climb or descent that starts at pts[k] (conflicting with `bad`) moved to
    the nearest point where the whole column keeps every limit the router keeps until t_end,
    a level leg at pts[k]'s height leading there. RefineError when the column reaches the
    ground (a take-off or landing stays where it is) or no clear column is found."""
    a = pts[k]
    m = k
    while m + 1 < len(pts) and math.dist(pts[m + 1][:2], a[:2]) < 1e-9:
        m += 1
    lo, hi = min(p[2] for p in pts[k : m + 1]), max(p[2] for p in pts[k : m + 1])
    where = f"a climb or descent at ({a[0]:.0f}, {a[1]:.0f}) now conflicts with {', '.join(bad)}"
    if m == k or lo < AIRBORNE_M:  # a sloped segment, or one at the ground: flown as it is
        raise RefineError(where)
    # every metre of the column, and where each zone's sphere is widest within it
    heights = [*(lo + d for d in range(math.ceil(hi - lo))), hi]
    heights += [min(hi, max(lo, w.center[2])) for w in router.hz.winds if w.id in bad]
    try:
        q = _nearest_clear(router, a, bad, t_end, heights)
    except RefineError as exc:
        raise RefineError(f"{where}: {exc}") from None
    out = [*pts[: k + 1], (q[0], q[1], a[2]), *move_start(pts[k + 1 :], a, q)]
    if any(
        conflicts(router.hz, u, v, t_end)
        for u, v in zip(out[k + 1 : m + 2], out[k + 2 : m + 2], strict=False)
    ):
        raise RefineError(f"{where}: the column at ({q[0]:.0f}, {q[1]:.0f}) is not clear")
    return out


def _nearest_clear(router, p, bad: list[str], t_end: float,
                   heights: list[float] | None = None) -> tuple[float, float]:  # fmt: skip
    """The nearest point to p where a hover until t_end at p's height (or at each of
    `heights`) keeps every limit the router keeps: first straight out of the keep-outs holding
    it, then on rings round p."""
    zs = heights or [p[2]]
    keep = _widest([k for z in zs for k in router.split_keepouts(bad, z)])
    cands = []
    for k in keep:
        if not k.contains(*p[:2]):
            continue
        if hasattr(k, "radius") and hasattr(k, "center"):
            q = out_of_disc(k, p, SLACK_M)
            if math.dist(q, p[:2]) <= _RING_MAX_M:  # farther: the hold is no longer near its task
                cands.append(q)
    cands.sort(key=lambda c: math.dist(c, p[:2]))
    r = _RING_STEP_M
    while r <= _RING_MAX_M:
        ring = [(p[0] + r * math.cos(2 * math.pi * k / _DIRECTIONS),
                 p[1] + r * math.sin(2 * math.pi * k / _DIRECTIONS)) for k in range(_DIRECTIONS)]  # fmt: skip
        cands += ring
        r += _RING_STEP_M
    for c in cands:
        if not any(k.contains(*c) for k in keep) and all(
            router.straight_ok(c, c, z, t_end) for z in zs
        ):
            return c
    raise RefineError(f"no clear point within {_RING_MAX_M:g} m of the hover at "
                      f"({p[0]:.0f}, {p[1]:.0f}) outside {', '.join(bad)}")  # fmt: skip


def _widest(keep: list) -> list:
    """The keep-outs with each set of concentric discs (a zone's at several heights) as its
    widest: the same union, and a point straight out of it clears the widest by SLACK_M."""
    widest: dict = {}
    rest = []
    for k in keep:
        if isinstance(k, Circle):
            c = tuple(k.center)
            if c not in widest or k.radius > widest[c].radius:
                widest[c] = k
        else:
            rest.append(k)
    return [*widest.values(), *rest]
