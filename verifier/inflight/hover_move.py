"""In-flight refinement, a hover whose point a hazard now covers (an announced wind zone that
goes live over a UAV holding there, a footprint revealed under it): the hover is taken to the
nearest point outside the keep-outs at its height, a short level leg flies it there at the
hover's start, and the hover keeps its end (the leg's time comes out of it). The caller moves
what followed the hover to start from the new point and re-routes it like any other leg."""

from __future__ import annotations

import math
from dataclasses import replace

from verifier.geometry.keepout import out_of_disc
from verifier.inflight.path import Piece, RefineError
from verifier.inflight.retime import retime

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
    end = (q[0], q[1], z)
    t1 = leg.old_t1
    wps = [replace(piece.head, t_s=t1, p=end)]
    wps += [replace(w, p=end) for w in piece.wps[1:] if w.t_s > t1]
    # the hover keeps its end; a leg longer than the hover leaves it no length (it is skipped)
    hover = Piece(wps, end, max(piece.old_t1, t1), True, True, [*piece.notes])
    return leg, hover


def _nearest_clear(router, p, bad: list[str], t_end: float) -> tuple[float, float]:
    """The nearest point to p where a hover at p's height until t_end keeps every limit the
    router keeps: first straight out of the keep-outs holding it, then on rings round p."""
    z = p[2]
    keep = router.split_keepouts(bad, z)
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
        if not any(k.contains(*c) for k in keep) and router.straight_ok(c, c, z, t_end):
            return c
    raise RefineError(f"no clear point within {_RING_MAX_M:g} m of the hover at "
                      f"({p[0]:.0f}, {p[1]:.0f}) outside {', '.join(bad)}")  # fmt: skip
