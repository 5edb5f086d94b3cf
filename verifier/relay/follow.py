"""A fast candidate relay track: follow a look-ahead centre of the served UAVs under the speed
and velocity-change limits. Only a candidate: the caller re-verifies it exactly."""

from __future__ import annotations

import math
from collections.abc import Sequence

from knowledge_base.distance import closest_point, point_segment_distance
from verifier.geometry.keepout import grow
from verifier.relay.track_check import (
    RelayProblem,
    Timed,
    outside_base,
    position,
)
from verifier.routing.router import route

LOOK_S = (-20.0, -10.0, 0.0, 10.0, 20.0, 30.0, 40.0)  # sample offsets around the target time
# Looking further ahead: a relay between a UAV coming home and one setting out round an avoided
# region must start across before the second is out (tried when the first look fails).
FAR_LOOK_S = (-20.0, 0.0, 20.0, 40.0, 60.0, 80.0)
DETOUR_LOOK_S = 60.0  # wind zones that become active this soon are already avoided
DETOUR_ROOM_M = 30.0
AVOID_ROOM_M = 40.0  # the relay keeps this much more than an avoided region's margin
REACH_ROOM_M = 60.0  # targets stay this far inside the base link's reach
IDLE_LOOK_S, IDLE_STEP_S = 900.0, 5.0  # how far ahead an idle relay looks for its next UAV
SAFETY = 0.97  # command a little under every limit, so 1 mm rounding still verifies


def _target(prob: RelayProblem, t: float, last: tuple[float, float],
            look_s: Sequence[float] = LOOK_S) -> tuple[float, float]:  # fmt: skip
    """The mean of the served UAVs' positions near t (those airborne, once any of them is out of
    the base area), pulled inside the base disc; with none out, where the next one comes out."""
    xs, ys = [], []
    for pts in prob.served.values():
        samples = [position(pts, t + dt) for dt in look_s]
        if not any(outside_base(prob, p) for p in samples):
            continue
        for p in samples:
            if p[2] > 0.01:
                xs.append(p[0])
                ys.append(p[1])
    if not xs:
        # No served UAV is out now: wait where the next one will come out.
        nxt = _next_active(prob, t)
        if nxt is None:
            return last
        xs, ys = [nxt[0]], [nxt[1]]
    return _within_reach(prob, (sum(xs) / len(xs), sum(ys) / len(ys)))


def _within_reach(prob: RelayProblem, p: tuple[float, float]) -> tuple[float, float]:
    """The point pulled inside the base link's reach and the geofence box."""
    tx, ty = p
    bx, by, _ = prob.base_xyz
    reach = _reach_m(prob)
    d = math.hypot(tx - bx, ty - by)
    if d > reach:
        tx, ty = bx + (tx - bx) * reach / d, by + (ty - by) * reach / d
    xmin, ymin, xmax, ymax = prob.box
    return (min(max(tx, xmin + 1), xmax - 1), min(max(ty, ymin + 1), ymax - 1))


def _reach_m(prob: RelayProblem) -> float:
    """How far from the base (horizontally) targets may lie: the base link's reach at the relay
    altitude less room to turn (a relay turning along the edge of its reach drifts outward
    before it can follow, so targets stay a turn's width inside it)."""
    dz = prob.altitude_m - prob.base_xyz[2]
    return math.sqrt(max(prob.base_m**2 - dz * dz, 0.0)) * SAFETY - REACH_ROOM_M


def _beside(prob: RelayProblem, p: tuple[float, float], c: tuple[float, float],
            n: tuple[float, float], radius_m: float) -> tuple[float, float]:  # fmt: skip
    """Where to aim to pass a wind disc (centre c) on the side n; on the opposite side instead
    when only that one is within the base link's reach (passing outside it loses the base)."""
    bx, by, _ = prob.base_xyz
    r = radius_m + 2 * DETOUR_ROOM_M
    near = (c[0] + n[0] * r, c[1] + n[1] * r)
    far = (c[0] - n[0] * r, c[1] - n[1] * r)
    reach = _reach_m(prob)
    if not math.hypot(near[0] - bx, near[1] - by) > reach >= math.hypot(far[0] - bx, far[1] - by):
        return near
    if point_segment_distance(c, p, far) >= radius_m + DETOUR_ROOM_M:
        return far
    # The way there cuts the disc: step round it, by the angle whose chord at r keeps the room.
    qx, qy = p[0] - c[0], p[1] - c[1]
    norm = math.hypot(qx, qy)
    qx, qy = (qx / norm, qy / norm) if norm > 1e-6 else (n[1], -n[0])
    turn = math.atan2(qy * n[0] - qx * n[1], -qx * n[0] - qy * n[1])  # from q to -n, signed
    step = math.copysign(min(2 * math.acos((radius_m + DETOUR_ROOM_M) / r), abs(turn)), turn)
    cs, sn = math.cos(step), math.sin(step)
    return (c[0] + r * (qx * cs - qy * sn), c[1] + r * (qx * sn + qy * cs))


def _next_active(prob: RelayProblem, t: float) -> tuple[float, float] | None:
    """Where the first served UAV to leave the base area after t will be when it does."""
    for k in range(1, int(IDLE_LOOK_S / IDLE_STEP_S) + 1):
        tt = t + k * IDLE_STEP_S
        for pts in prob.served.values():
            p = position(pts, tt)
            if outside_base(prob, p):
                return (p[0], p[1])
    return None


def _detour(prob: RelayProblem, p: tuple[float, float], goal: tuple[float, float], t: float,
            coast: tuple[float, float], reach_side: bool, memo: dict | None = None):  # fmt: skip
    """Keep the goal out of avoided regions (nearest point outside), route around them on the
    corner graph when the way crosses one, and aim beside wind discs that become active (on
    the side the way passes, or with reach_side the side within the base link's reach)."""
    goal = _within_reach(prob, _outside_avoided(prob, goal))
    for region, margin_m in prob.avoid:
        if (
            min(region.segment_distance(p, goal), region.segment_distance(p, coast))
            < margin_m + AVOID_ROOM_M
        ):
            key = (p, goal)  # the two ways of passing wind discs share a prefix: one route
            if memo is None or key not in memo:
                way = _route_around(prob, p, goal)
                if memo is not None:
                    memo[key] = way
            way = memo[key] if memo is not None else way
            if way is not None:
                return way
    discs = []
    for c, radius_m, active_s in prob.winds:
        dz = prob.altitude_m - c[2]
        if t + DETOUR_LOOK_S > active_s and radius_m > abs(dz):
            discs.append(((c[0], c[1]), math.sqrt(radius_m * radius_m - dz * dz)))
    for c, radius_m in discs:
        room = radius_m + DETOUR_ROOM_M
        if point_segment_distance(c, p, coast) < room:
            goal = coast
        elif point_segment_distance(c, p, goal) >= room:
            continue
        dx, dy = goal[0] - p[0], goal[1] - p[1]
        foot = closest_point(c, p, goal)
        ux, uy = foot[0] - c[0], foot[1] - c[1]
        if math.hypot(ux, uy) < 1e-6:
            ux, uy = -dy, dx
        norm = math.hypot(ux, uy) or 1.0
        nx, ny = ux / norm, uy / norm  # from the centre towards the side the way passes
        if reach_side:
            return _beside(prob, p, c, (nx, ny), radius_m)
        r = radius_m + 2 * DETOUR_ROOM_M
        return (c[0] + nx * r, c[1] + ny * r)
    return goal


def _outside_avoided(prob: RelayProblem, goal: tuple[float, float]) -> tuple[float, float]:
    """The goal, or the nearest point of an avoided region's widened boundary if inside it."""
    for region, margin_m in prob.avoid:
        if region.distance(goal[0], goal[1]) >= margin_m + AVOID_ROOM_M:
            continue
        ring = grow(region, margin_m + 2 * AVOID_ROOM_M).boundary()
        best, best_d = goal, math.inf
        for a, b in zip(ring, ring[1:] + ring[:1], strict=False):
            q = _closest(goal, a, b)
            d = math.dist(goal, q)
            if d < best_d:
                best, best_d = q, d
        goal = best
    return goal


def _closest(p, a, b) -> tuple[float, float]:
    dx, dy = b[0] - a[0], b[1] - a[1]
    n = dx * dx + dy * dy
    s = 0.0 if n == 0 else max(0.0, min(1.0, ((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / n))
    return (a[0] + s * dx, a[1] + s * dy)


def _route_around(prob: RelayProblem, p, goal):
    """The first corner of a route around the avoided regions (None if there is none)."""
    avoid = [(r, m + AVOID_ROOM_M / 2) for r, m in prob.avoid]  # the relay may be in the outer band
    res = route(p, goal, prob.altitude_m, [], avoid, 0.0, prob.box)
    if res.points is None or len(res.points) < 2:
        return None
    return _within_reach(prob, res.points[1])


def _step(v: tuple[float, float], want: tuple[float, float], limit: float) -> tuple[float, float]:
    dx, dy = want[0] - v[0], want[1] - v[1]
    d = math.hypot(dx, dy)
    if d <= limit:
        return want
    return (v[0] + dx * limit / d, v[1] + dy * limit / d)


def follow_track(
    prob: RelayProblem,
    knots: Sequence[float],
    reach_side: bool = False,
    look_s: Sequence[float] = LOOK_S,
    memo: dict | None = None,
) -> list[Timed]:
    """Knot positions (1 mm) of a relay that chases its target, braking so that it can stop.
    reach_side: pass wind discs on the side within the base link's reach (see _beside);
    look_s: the sample offsets of the served UAVs' positions the target is the mean of;
    memo: routes round avoided regions already found, (p, goal) -> first corner (same answers)."""
    vmax = prob.max_speed_mps * SAFETY
    dv = prob.accel_limit_mps * SAFETY
    p, v = prob.start_xy, prob.start_velocity
    out: list[Timed] = [(knots[0], (p[0], p[1], prob.altitude_m))]
    for k in range(len(knots) - 1):
        dt = knots[k + 1] - knots[k]
        remaining = len(knots) - 1 - k  # segments left, this one included
        brake_s = (math.hypot(*v) / dv + 1) * dt
        coast = (p[0] + v[0] * brake_s, p[1] + v[1] * brake_s)
        target = _target(prob, knots[k + 1], p, look_s)
        goal = _detour(prob, p, target, knots[k], coast, reach_side, memo)
        gx, gy = goal[0] - p[0], goal[1] - p[1]
        dist = math.hypot(gx, gy)
        # distance needed to brake from speed s in steps of dv per segment of dt: ~ s^2 dt / (2 dv)
        speed = min(vmax, math.sqrt(2 * dv * dist / dt) if dist > 0 else 0.0, dist / dt)
        if prob.stop_at_end:
            speed = min(speed, dv * remaining)  # always able to be back to hover at the end
        want = (0.0, 0.0) if dist == 0 else (gx / dist * speed, gy / dist * speed)
        v = _step(v, want, dv)
        p = (round(p[0] + v[0] * dt, 3) + 0.0, round(p[1] + v[1] * dt, 3) + 0.0)
        v = ((p[0] - out[-1][1][0]) / dt, (p[1] - out[-1][1][1]) / dt)
        out.append((knots[k + 1], (p[0], p[1], prob.altitude_m)))
    return out
