"""The errors LLMs make, injected into valid missions (text edits) and valid plans (waypoints)."""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, replace
from itertools import pairwise


@dataclass(frozen=True)
class ProgramFault:
    """An edit to the mission text: the first match of `pattern` becomes `replacement`."""

    kind: str
    description: str
    pattern: str
    replacement: str
    expected: tuple[str, ...]  # the codes a verifier that understood the fault would give

    def inject(self, text: str) -> str | None:
        """The faulty text, or None when the program has nothing this fault can edit."""
        new, n = re.subn(self.pattern, self.replacement, text, count=1, flags=re.M)
        return new if n and new != text else None


PROGRAM_FAULTS = (
    ProgramFault(
        "wrong-altitude",
        "the searcher's scan altitude raised above the ceiling (30 m -> 400 m)",
        r"^(\s*scan [^\n]*with infrared[^\n]*altitude )\d+(\.\d+)? m",
        r"\g<1>400 m",
        ("CRF-E303",),
    ),
    ProgramFault(
        "missing-mapping-dependency",
        "`after mapping.done` (or `.covered(...)`) deleted from the search task",
        r"^(task \w+ by UAV2) after mapping\.(?:done|covered\([^)]*\))",
        r"\1",
        ("CRF-E304",),
    ),
    ProgramFault(
        "relay-out-of-range",
        "the moving relay replaced by a station at the base (`relay` -> `station base`)",
        r"^(\s*)relay [\w, ]+? altitude",
        r"\1station base altitude",
        ("CRF-E401",),
    ),
    ProgramFault(
        "wrong-role",
        "the searcher bound to the relay role (`UAV2 as searcher` -> `UAV2 as relay`)",
        r"^(\s*UAV2 as) searcher\b",
        r"\1 relay",
        ("CRF-E104",),
    ),
    ProgramFault(
        "wrong-payload",
        "the searcher's thermal scan asked of its missing mapping camera (infrared -> scene)",
        r"^(\s*scan [^\n]*with) infrared\b",
        r"\1 scene",
        ("CRF-E104",),
    ),
    ProgramFault(
        "wrong-unit",
        "a scan altitude in seconds (`altitude 30 m` -> `altitude 30 s`)",
        r"^(\s*scan [^\n]*altitude \d+(?:\.\d+)?) m\b",
        r"\1 s",
        ("CRF-E103",),
    ),
    ProgramFault(
        "deadline-too-short",
        "the deadline cut to 5 min",
        r"^(\s*deadline) \d+(?:\.\d+)? (?:min|s|h)\b",
        r"\1 5 min",
        ("CRF-E203",),
    ),
    ProgramFault(
        "avoided-region-entered",
        "sector A avoided, and the searcher sent to its centre first",
        r"^(constraints \{\n)((?:.*\n)*?)(task \w+ by UAV2[^\n]*\{\n)(\s*takeoff [^\n]*\n)",
        r"\1  avoid sector A\n\2\3\4  goto center of sector A altitude 60 m\n",
        ("CRF-E306", "CRF-E308"),
    ),
    ProgramFault(
        "looser-duplicate",
        "the inspector's link tightened to 100 m, then restated looser (390 m) as the last word",
        r"^(\s*)link (UAV1) -- (UAV\d+) <= \d+(?:\.\d+)? m[^\n]*$",
        r"\1link \2 -- \3 <= 100 m\n\1link \2 -- \3 <= 390 m",
        ("CRF-E401", "CRF-E402"),
    ),
    ProgramFault(
        "reversed-link",
        "the inspector's link written the other way round (`link UAV3 -- UAV1`) and the moving "
        "relay replaced by a station at the base: the knowledge base's rule 3 still holds",
        r"^(\s*link )(UAV1) -- (UAV\d+)( <= [^\n]*\n)((?:.*\n)*?)(\s*)relay [\w, ]+? altitude",
        r"\1\3 -- \2\4\5\6station base altitude",
        ("CRF-E401",),
    ),
)
PLAN_FAULT_KINDS = ("route-through-obstacle", "ceiling-edge", "join-velocity-step")
PLAN_FAULT_CODES = {
    "route-through-obstacle": ("CRF-E301",),
    "ceiling-edge": ("CRF-E303",),
    "join-velocity-step": ("CRF-U901",),
}


def _inside_point(obstacle) -> tuple[float, float]:
    solid = obstacle.solid()
    return float(solid.center[0]), float(solid.center[1])


def _nearest_waypoint(plan, point, top_m: float):
    """(uav, index, distance) of the airborne waypoint below top_m nearest point (x, y),
    or of any airborne one when none flies that low; None for a plan without flight."""
    best = None
    for uid, track in sorted(plan.uavs.items()):
        wps = track.waypoints
        for k in range(1, len(wps) - 1):
            z = wps[k].p[2]
            if z <= 1.0:
                continue
            d = math.dist(wps[k].p[:2], point) + (0.0 if z < top_m else 1e6)
            if best is None or d < best[2]:
                best = (uid, k, d)
    return best


def _speed(a, b) -> float:
    dt = b.t_s - a.t_s
    return math.dist(a.p, b.p) / dt if dt > 0 else 0.0


def _moved(wps: list, k: int, q: tuple[float, float, float]) -> tuple[list, float]:
    """The waypoints with wps[k] at q, the two segments touching it slowed to no more than their
    old speeds (the track's fastest for one that was a hover), later waypoints delayed to
    match: moved alone, the point would be a jump the UAV could not fly, and the flight would
    then cut the corner instead of flying into the obstacle. Returns (waypoints, delay_s)."""
    fastest = max(_speed(a, b) for a, b in pairwise(wps))
    new = list(wps)
    new[k] = replace(wps[k], p=q)
    delay = 0.0
    for j in (k - 1, k):  # the segments j -> j + 1 that end or start at the moved point
        old_dt = wps[j + 1].t_s - wps[j].t_s
        v = _speed(wps[j], wps[j + 1]) or fastest
        delay += max(0.0, math.dist(new[j].p, new[j + 1].p) / v - old_dt) if v > 0 else 0.0
        for i in range(j + 1, len(new)):
            new[i] = replace(new[i], t_s=round(wps[i].t_s + delay, 3))
    return new, delay


def obstacle_fault(plan, scene):
    """The plan with one waypoint moved into the known obstacle nearest to a low waypoint
    (inside its footprint, at half its height), kept flyable: (plan, description) or None if
    none fits."""
    options = []
    for obstacle in scene.known_obstacles():
        point = _inside_point(obstacle)
        near = _nearest_waypoint(plan, point, obstacle.height_m)
        if near is not None:
            options.append((near[2], obstacle.id, point, obstacle.height_m, near))
    if not options:
        return None
    _, oid, (x, y), height_m, (uid, k, _) = min(options)
    track = plan.uavs[uid]
    q = (round(x, 3), round(y, 3), round(height_m / 2, 3))
    wps, delay = _moved(list(track.waypoints), k, q)
    uavs = dict(plan.uavs)
    uavs[uid] = replace(track, waypoints=tuple(wps))
    desc = f"{uid} waypoint {k} (t = {wps[k].t_s:.1f} s) moved into obstacle {oid}"
    if delay > 0:
        desc += f", the rest of its track {delay:.1f} s later"
    return replace(plan, uavs=uavs), desc


def ceiling_fault(plan, scene):
    """The plan with its highest UAV's cruise lifted to exactly the ceiling (every waypoint
    within 15 m of its top altitude): planned at the ceiling, flown a little above it.
    (plan, description) or None."""
    ceiling = float(scene.area.ceiling_m)
    tops = {u: max(w.p[2] for w in t.waypoints) for u, t in plan.uavs.items()}
    if not tops:
        return None
    uid = max(sorted(tops), key=lambda u: tops[u])
    top = tops[uid]
    if top <= 0:
        return None
    track = plan.uavs[uid]
    wps = [
        replace(w, p=(w.p[0], w.p[1], ceiling)) if w.p[2] >= top - 15.0 else w
        for w in track.waypoints
    ]
    lifted = sum(1 for a, b in zip(wps, track.waypoints, strict=True) if a is not b)
    # the climb to it: waypoints below are left, so lengthen nothing; the step up is small
    uavs = dict(plan.uavs)
    uavs[uid] = replace(track, waypoints=tuple(wps))
    return replace(plan, uavs=uavs), (
        f"{uid}'s {lifted} waypoints at {top:g} m lifted to the ceiling ({ceiling:g} m)"
    )


def join_fault(plan, scene):
    """The plan with one acceleration ramp cut out at an action boundary: from rest the UAV is
    timed straight at its cruise speed (the path unchanged, the rest of its track earlier), a
    velocity step no airframe flies. (plan, description) or None."""
    for uid, track in sorted(plan.uavs.items()):
        wps = list(track.waypoints)
        for k in range(1, len(wps) - 2):
            rest_before = _speed(wps[k - 1], wps[k]) < 1e-6
            if not rest_before or wps[k].action == wps[k - 1].action or wps[k].p[2] <= 1.0:
                continue
            j = k + 1
            while (
                j < len(wps) - 1
                and _speed(wps[j], wps[j + 1]) < 8.0
                and abs(wps[j + 1].p[2] - wps[j].p[2]) < 1e-6
            ):
                j += 1
            if j >= len(wps) - 1 or j == k + 1 or _speed(wps[j], wps[j + 1]) < 8.0:
                continue
            v = _speed(wps[j], wps[j + 1])
            path = sum(math.dist(a.p, b.p) for a, b in pairwise(wps[k : j + 1]))
            t_j = round(wps[k].t_s + path / v, 3)
            early = wps[j].t_s - t_j
            new = wps[: k + 1] + [replace(w, t_s=round(w.t_s - early, 3)) for w in wps[j:]]
            uavs = dict(plan.uavs)
            uavs[uid] = replace(track, waypoints=tuple(new))
            return replace(plan, uavs=uavs), (
                f"{uid}'s ramp from rest at t = {wps[k].t_s:.1f} s (`{wps[k - 1].action}` -> "
                f"`{wps[k].action}`) cut: {v:.1f} m/s at once"
            )
    return None


PLAN_FAULTS = {
    "route-through-obstacle": obstacle_fault,
    "ceiling-edge": ceiling_fault,
    "join-velocity-step": join_fault,
}
