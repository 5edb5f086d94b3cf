"""Property tests: random perturbations of the valid 3-UAV plan against an independent oracle that
samples every 0.1 s. The checker never says valid when the oracle sees a violation, it reports
every code the oracle finds, and every counterexample it gives is real when replayed."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tests.support.checks import make_kb, make_plan, make_rules, make_scene, move_waypoint
from verifier.checks.run import check

SCENE = make_scene()
KB = make_kb()
STEP_S = 0.1
BASE_R = 50.0


def sample(plan, dt=STEP_S):
    """Times and per-UAV positions every dt, by our own interpolation."""
    end = max(t.waypoints[-1].t_s for t in plan.uavs.values())
    ts = np.arange(0.0, end + dt, dt)
    pos = {}
    for uav, track in plan.uavs.items():
        t = np.array([w.t_s for w in track.waypoints])
        p = np.array([w.p for w in track.waypoints])
        pos[uav] = np.stack([np.interp(ts, t, p[:, i]) for i in range(3)], axis=1)
    return ts, pos


def sensor_on(plan, uav, ts, sensor):
    wps = plan.uavs[uav].waypoints
    t = np.array([w.t_s for w in wps])
    k = np.clip(np.searchsorted(t, ts, side="right") - 1, 0, len(wps) - 1)
    return np.array([wps[i].sensor == sensor and i < len(wps) - 1 for i in k])


def action_of(plan, uav, ts):
    wps = plan.uavs[uav].waypoints
    t = np.array([w.t_s for w in wps])
    k = np.clip(np.searchsorted(t, ts, side="right") - 1, 0, len(wps) - 2)
    return [(wps[i].action, wps[i].task) for i in k]


def oracle(plan, rules, scene):
    """The codes a dense 0.1 s sampling finds (a subset of the true violations)."""
    ts, pos = sample(plan)
    found = set()
    up = {u: p[:, 2] > 1e-6 for u, p in pos.items()}
    out = {u: up[u] & (np.hypot(p[:, 0], p[:, 1]) > BASE_R) for u, p in pos.items()}
    clear = rules.clearance_m + rules.airframe_radius_m + rules.tracking_margin_m
    for ob in scene.known_obstacles():
        solid = ob.solid()
        for p in pos.values():
            near = np.hypot(p[:, 0] - solid.center[0], p[:, 1] - solid.center[1]) < 60
            if any(solid.distance(*q) < clear for q in p[near]):
                found.add("CRF-E301")
    sep = max(rules.separation_m, 2 * rules.airframe_radius_m) + 2 * rules.tracking_margin_m
    names = sorted(pos)
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            d = np.linalg.norm(pos[a] - pos[b], axis=1)
            if np.any(up[a] & up[b] & (d < sep)):
                found.add("CRF-E302")
    for band in rules.bands:
        acts = action_of(plan, band.uav, ts)
        z = pos[band.uav][:, 2]
        during = np.array([a in ("scan", "orbit") and t == band.task for a, t in acts])
        if np.any(during & ((z < band.low_m - 1e-6) | (z > band.high_m + 1e-6))):
            found.add("CRF-E303")
    if any(np.any(p[:, 2] > rules.ceiling_m + 1e-6) for p in pos.values()):
        found.add("CRF-E303")
    found |= _rule2(plan, rules, ts, pos)
    m = rules.tracking_margin_m
    for p in pos.values():
        outside = (np.abs(p[:, 0]) > 1000 - m) | (np.abs(p[:, 1]) > 1000 - m)
        if np.any(outside & (np.hypot(p[:, 0], p[:, 1]) > BASE_R)):
            found.add("CRF-E305")
    for zone in scene.known_wind_zones(0.0):
        lim = zone.radius_m + rules.wind.margin_m + m
        for p in pos.values():
            d = np.linalg.norm(p - np.array(zone.center), axis=1)
            if np.any((ts >= zone.active_s) & (d < lim)):
                found.add("CRF-E307")
    for link in rules.links:
        a = link.a
        pb = np.zeros_like(pos[a]) if link.b == "base" else pos[link.b]
        lim = link.max_m - (m if link.b == "base" else 2 * m)
        d = np.linalg.norm(pos[a] - pb, axis=1)
        grounded = np.zeros(len(ts), bool) if link.b == "base" else ~up[link.b]
        if np.any(out[a] & ((d > lim) | grounded)):
            found.add("CRF-E401")
    prov = {u for u, t in plan.uavs.items() if any(w.provisional for w in t.waypoints)}
    relays = {r for ln in rules.links for r, o in ((ln.a, ln.b), (ln.b, ln.a))
              if o in prov and r in plan.uavs and plan.uavs[r].role == "relay"}  # fmt: skip
    for u, track in plan.uavs.items():
        allowance = rules.detour_allowance_s if u in prov | relays else 0
        airborne_t = ts[up[u]]
        if len(airborne_t) and rules.deadline_s is not None:
            if airborne_t[-1] + allowance > rules.deadline_s + STEP_S:
                found.add("CRF-E203")
        if up[u].sum() * STEP_S > rules.usable_endurance_s - allowance + STEP_S:
            found.add("CRF-E203")
        last = track.waypoints[-1].p
        pad = scene.uav_start(u).position
        if last[2] > 1e-6 or math.hypot(last[0] - pad[0], last[1] - pad[1]) > 0.5:
            found.add("CRF-E205")
    return found


def _rule2(plan, rules, ts, pos):
    """Rule 2 by sampling: low outside the base area over a point no footprint has held yet."""
    mappers = [u for u in plan.uavs if any(w.sensor == "scene" for w in plan.uavs[u].waypoints)]
    shots = []  # (t, x, y, r) of every sampled footprint
    for u in mappers:
        on = sensor_on(plan, u, ts, "scene") & (pos[u][:, 2] > 0)
        shots.append(np.column_stack([ts[on], pos[u][on]]))
    shots = np.concatenate(shots) if shots else np.zeros((0, 4))
    for rule in rules.altitudes:
        if not rule.over_unmapped:
            continue
        p = pos[rule.uav]
        low = (p[:, 2] < rule.limit_m - 1e-6) & (np.hypot(p[:, 0], p[:, 1]) > BASE_R)
        for i in np.nonzero(low)[0][::5]:
            x, y = p[i, 0], p[i, 1]
            before = shots[shots[:, 0] <= ts[i]]
            held = np.hypot(before[:, 1] - x, before[:, 2] - y) <= before[:, 3]
            if not held.any():
                return {"CRF-E304"}
    return set()


def replay(plan, rules, scene, d):
    """A counterexample is real: positions are the plan's, and the value breaks the limit."""
    c = d.counterexample
    if c is None or c.t_s is None:
        return
    for uav, p in c.positions.items():
        assert np.allclose(plan.uavs[uav].position(c.t_s), p, atol=1e-6), (d.message, uav)
    ps = list(c.positions.values())
    if d.code == "CRF-E301":
        solid = next(o for o in scene.known_obstacles() if o.id in d.message).solid()
        assert (
            solid.distance(*ps[0]) == np.float64(c.value)
            or abs(solid.distance(*ps[0]) - c.value) < 1e-6
        )
        assert c.value < c.limit
    elif d.code == "CRF-E302":
        assert abs(math.dist(ps[0], ps[1]) - c.value) < 1e-6 and c.value < c.limit
    elif d.code == "CRF-E304":
        assert ps[0][2] < c.limit and math.hypot(ps[0][0], ps[0][1]) > BASE_R - 3.0 - 1e-6
    elif d.code == "CRF-E307":
        zone = next(z for z in scene.wind_zones if z.id in d.message)
        assert abs(math.dist(ps[0], zone.center) - c.value) < 1e-6 and c.value < c.limit
        assert c.t_s >= zone.active_s - 1e-9
    elif d.code == "CRF-E401" and c.value:
        if len(ps) == 2:
            assert abs(math.dist(ps[0], ps[1]) - c.value) < 1e-6
        assert c.value > c.limit
    elif d.code == "CRF-E401":
        grounded = c.extra["grounded"]
        assert c.positions[grounded][2] <= 1e-6
    elif d.code == "CRF-E203":
        assert c.value > c.limit


def perturb(plan, rules, kind, data):
    if kind == "deadline":
        return plan, replace(rules, deadline_s=data.draw(st.floats(300.0, 900.0)))
    if kind == "relay":
        dx, dy = data.draw(st.floats(-400, 400)), data.draw(st.floats(-400, 400))
        for k, w in enumerate(plan.uavs["UAV3"].waypoints):
            if w.p[:2] == (200.0, 300.0):
                plan = move_waypoint(plan, "UAV3", k, (200.0 + dx, 300.0 + dy, 110.0))
        return plan, rules
    uav = data.draw(st.sampled_from(["UAV1", "UAV2", "UAV3"]))
    n = len(plan.uavs[uav].waypoints)
    k = data.draw(st.integers(2, n - 3))
    w = plan.uavs[uav].waypoints[k]
    if kind == "lower":
        factor = data.draw(st.floats(0.0, 1.0))
        return move_waypoint(plan, uav, k, (w.p[0], w.p[1], w.p[2] * factor)), rules
    ob = data.draw(st.sampled_from(SCENE.known_obstacles()))
    c = ob.solid().center
    dx, dy = data.draw(st.floats(-30, 30)), data.draw(st.floats(-30, 30))
    return move_waypoint(plan, uav, k, (c[0] + dx, c[1] + dy, data.draw(st.floats(0, 70)))), rules


@settings(
    max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(kind=st.sampled_from(["obstacle", "lower", "relay", "deadline"]), data=st.data())
def test_checker_is_never_less_strict_than_dense_sampling(kind, data):
    plan, rules = perturb(make_plan(), make_rules(), kind, data)
    report = check(plan, rules, SCENE, KB)
    seen = oracle(plan, rules, SCENE)
    if seen:
        assert report.verdict == "invalid"
    missing = seen - set(report.codes())
    assert not missing, (missing, [d.message for d in report.diagnostics])
    for d in report.diagnostics:
        if d.is_error:
            replay(plan, rules, SCENE, d)


def test_oracle_agrees_the_reference_plan_is_valid():
    plan, rules = make_plan(), make_rules()
    assert oracle(plan, rules, SCENE) == set()
    assert check(plan, rules, SCENE, KB).verdict == "valid"
