"""The program's own stated rules on the true state: altitude bounds and bands (E303, E304),
avoided regions (E306), a stated separation (E302, over the pairs the broad phase finds)."""

from __future__ import annotations

import math
from typing import Any


def program_checks(mon: Any, t_s: float, pos: dict, airborne: dict, segs: dict) -> None:
    """Flag the verification's Rules (when the monitor has them) at t_s. `segs[u]` is the
    (task, action) of the plan segment u is flying, or (None, None)."""
    rules = mon.rules
    if rules is None:
        return
    for r in getattr(rules, "altitudes", ()) or ():
        _altitude(mon, r, t_s, pos, airborne)
    for b in getattr(rules, "bands", ()) or ():
        if b.uav not in pos or not airborne[b.uav]:
            continue
        task, action = segs.get(b.uav, (None, None))
        z = pos[b.uav][2]
        on = task == b.task and action in ("scan", "orbit")
        bad = on and not (b.low_m <= z <= b.high_m)
        mon._flag(
            ("CRF-E303", b.uav, f"band:{b.task}"),
            bad,
            t_s,
            f"{b.uav} at {z:.1f} m outside {b.low_m:g}..{b.high_m:g} m during {b.task}",
            z,
        )
    for a in getattr(rules, "avoids", ()) or ():
        for u, p in sorted(pos.items()):
            d = a.region.distance(p[0], p[1])
            mon._flag(
                ("CRF-E306", u, f"avoid:{a.label}"),
                airborne[u] and d < a.margin_m,
                t_s,
                f"{u} {d:.1f} m from avoided {a.label} (margin {a.margin_m:g} m)",
                d,
            )
    sep = float(getattr(rules, "separation_m", 0.0) or 0.0)
    if sep > mon.limits.collision_distance_m:
        for a, b in mon.near_pairs(pos, airborne, sep, "stated:"):
            d = math.dist(pos[a], pos[b])
            close = airborne[a] and airborne[b] and d < sep
            mon._flag(
                ("CRF-E302", a, f"stated:{b}"),
                close,
                t_s,
                f"{a} and {b} {d:.1f} m apart, stated separation {sep:g} m",
                d,
            )


def _altitude(mon: Any, r: Any, t_s: float, pos: dict, airborne: dict) -> None:
    if r.uav not in pos:
        return
    p = pos[r.uav]
    applies = airborne[r.uav] and mon.outside_base(p)
    if r.over_unmapped:
        applies = applies and not mon.ground.is_mapped(p[0], p[1], t_s)
    z = p[2]
    broken = applies and (z < r.limit_m if r.op == ">=" else z > r.limit_m)
    code = "CRF-E304" if r.over_unmapped else "CRF-E303"
    where = " over unmapped ground" if r.over_unmapped else ""
    msg = f"{r.uav} at {z:.1f} m{where}, stated altitude {r.op} {r.limit_m:g} m" if broken else ""
    mon._flag((code, r.uav, f"alt{r.op}{r.limit_m:g}"), broken, t_s, msg, z)
