"""Failsafes: link lost beyond a grace time -> hold, then return; endurance reserve -> return;
abort -> every UAV home. Each is a decision in the trace."""

from __future__ import annotations

import math

from runtime.schedule import BrakeThen, HoldReference, return_home
from verifier.geometry.keepout import out_of_disc, wind_disc
from verifier.plan import AIRBORNE_M
from verifier.relay.follow import REACH_ROOM_M
from verifier.routing import router as routing

PREDICT_DT_S = 0.5  # the relay's planned track is checked against a return at this step
# An escort that also serves UAVs on their plan sends them home too once one of the UAVs is
# farther than the link less the tracking margin less this from the escort's goal: the
# escort's lag (~2 s at cruise, 19 m) plus what the gap grows while the recalled UAVs brake and
# climb to the transit altitude as the others fly home (~12 s at 9.5 m/s, half of it: ~60 m).
ESCORT_ROOM_M = 100.0


def failsafes(sim, u: str, U, t: float, S) -> None:
    """Apply the failsafes to UAV u at t (S: the true states)."""
    lim, st = sim.lim, sim.st
    if U.mode in ("return", "landed", "grounded"):
        return
    if U.mode == "escort":
        if not U.ref.airborne():
            send_home(sim, [u], t, S, "the UAVs it escorted have landed")
        else:
            _keep_together(sim, U.ref, t, S)
        return
    if U.mode == "plan" and U.airborne and sim.roles.get(u) == "relay" and _team_down(sim, u):
        send_home(sim, [u], t, S, "the UAVs it serves have landed or stay on their pads")
        return
    if U.airborne and U.flown_s >= lim.usable_endurance_s:
        send_home(sim, [u], t, S, "endurance reserve reached", stay_with=False)
        return
    if U.mode == "plan" and t >= U.blocked_from_s:
        send_home(sim, [u], t, S, "provisional leg blocked by revealed obstacles, no refined plan")
        return
    if U.mode == "plan" and U.airborne and _low_ahead(sim, u, U, t):
        send_home(sim, [u], t, S, "its planned track goes below the transit altitude over "
                  "ground left unmapped (a UAV that was to map it left its plan)")  # fmt: skip
        return
    ok = sim.monitor.link_ok.get(u, True)
    if ok or not U.airborne:
        U.link_bad_since = None
    elif U.link_bad_since is None:
        U.link_bad_since = t
    if U.mode == "plan" and U.link_bad_since is not None and t - U.link_bad_since > st.link_grace_s:
        U.mode, U.hold_since = "hold", t
        U.ref = BrakeThen(t, S[u][0], S[u][2], sim.lim.accel_mps2, lambda _t, q: HoldReference(q))
        sim.decision(
            t, "failsafe_hold", uavs=[u], reason=f"link lost for more than {st.link_grace_s:g} s"
        )
        _escort(sim, [u], t)  # its relay comes (its planned track lost it)
    elif U.mode == "hold" and U.hold_since is not None and t - U.hold_since > st.link_hold_s:
        send_home(sim, [u], t, S, "link not restored while holding")


def _low_ahead(sim, u: str, U, t: float) -> bool:
    """Once a UAV has left its plan (sent home, held, escorting, kept on its pad), the ground a
    UAV still on its plan was to find mapped may never be (nine seed 10: UAV4, sent home by a
    wind alert, was to map UAV2's next strips; UAV2 scanned them at 30 m, CRF-E304). Does u's
    planned track go below the transit altitude outside the base area over ground not mapped
    now within the time to brake and the tracking margin (checked every PREDICT_DT_S)?"""
    if all(X.mode == "plan" for X in sim.uavs.values()):
        return False  # the verified plan holds: its mapping comes as planned
    lim = sim.lim
    ahead_s = lim.cruise_speed_mps / lim.accel_mps2 + lim.tracking_margin_m / lim.cruise_speed_mps
    n = math.ceil((ahead_s + 1.0) / PREDICT_DT_S)
    for k in range(n + 1):
        tk = t + k * PREDICT_DT_S
        if tk > U.ref.end_s:
            break
        p = U.ref.at(tk)[0]
        if p[2] <= AIRBORNE_M or p[2] >= lim.safe_transit_altitude_m:
            continue
        if sim.monitor.outside_base(p) and not sim.ground.is_mapped(p[0], p[1], t):
            return True
    return False


def send_home(sim, uids: list[str], t: float, S, reason: str, stay_with: bool = True) -> None:
    """Brake, climb to the transit altitude (with the tracking margin: the ground below may not
    be mapped), fly home around the announced wind zones and avoided regions, and land
    (airborne UAVs not already going). A relay sent home with UAVs it serves whose way home
    its own would not keep in range escorts them instead (unless `stay_with` is False: its
    endurance is spent)."""
    sent = []
    transit = sim.lim.safe_transit_altitude_m + sim.lim.tracking_margin_m
    for u in uids:
        U = sim.uavs[u]
        if U.mode in ("return", "landed") or not U.airborne:
            continue
        pad = sim.view.pads[u]
        U.mode = "return"
        U.ref = return_home(t, S[u][0], pad, transit, sim.lim, S[u][2], _way_home(sim, pad))
        sent.append(u)
    stay = [r for r in sent if stay_with and sim.roles.get(r) == "relay" and _lost(sim, r, t)]
    sent = [u for u in sent if u not in stay]
    if sent:
        sim.decision(t, "failsafe_return", uavs=sent, reason=reason)
    for r in stay:
        served = served_by(sim, r)
        sim.uavs[r].mode, sim.uavs[r].ref = "escort", EscortReference(sim, r, served)
        sim.decision(t, "relay_escort", uavs=[r], serving=served,
                     reason=f"sent home ({reason}); its way home would lose "
                     f"{', '.join(_off(sim, r))}")  # fmt: skip
    if sent or stay:
        _cancel_launches(sim, t)
        _escort(sim, sent, t)


def _off(sim, relay: str) -> list[str]:
    """The airborne UAVs this relay serves that are off their plans (going home or held)."""
    return [u for u in served_by(sim, relay)
            if sim.uavs[u].airborne and sim.uavs[u].mode in ("return", "hold")]  # fmt: skip


def _lost(sim, relay: str, t: float) -> bool:
    """Would the relay's own way home lose one of the UAVs it serves that are off their plans
    before they are home (or have they lost it already)?"""
    off = _off(sim, relay)
    return bool(off) and not _plan_keeps(sim, relay, off, t)


def served_by(sim, relay: str) -> list[str]:
    """The UAVs this relay serves: those a link rule pairs with it (a stated link, or rule 3
    with one relay), and those of an any-relay rule that its `relay` action lists
    (Rules.relay_serves: its team). A UAV that no relay it may depend on lists (one a station
    relay covers) is served by the nearest airborne one of those relays."""
    serves = getattr(sim.monitor.rules, "relay_serves", ()) or ()
    relays = sorted(u for u, r in sim.roles.items() if r == "relay")
    out = set()
    for ln in sim.monitor.links:
        for a, b in ((ln.a, ln.b), (ln.b, ln.a)):
            if a in ("base", "@relay", relay):
                continue
            if b == relay:
                out.add(a)
            elif b == "@relay" and relay in (ln.any_of or relays):
                cands = ln.any_of or relays
                listed = [r for r, u in serves if u == a and r in cands]
                if relay in listed or (not listed and _nearest_up(sim, a, cands) == relay):
                    out.add(a)
    return sorted(out)


def _team_down(sim, relay: str) -> bool:
    """Launches were cancelled and every UAV this relay serves is down for good (landed, or
    kept on its pad): its planned track would follow no one. (With one relay a cancel comes
    with that relay escorting or sent home itself, so this is for a fleet of teams.)"""
    if not any(X.mode == "grounded" for X in sim.uavs.values()):
        return False
    served = served_by(sim, relay)
    return bool(served) and all(sim.uavs[x].mode in ("landed", "grounded") for x in served)


def _nearest_up(sim, uav: str, relays) -> str | None:
    """The airborne relay of `relays` nearest `uav` now (ties: the first id), or None."""
    p = sim.last_state[uav][0]
    up = [(math.dist(p, sim.last_state[r][0]), r) for r in relays
          if r in sim.uavs and sim.uavs[r].airborne]  # fmt: skip
    return min(up)[1] if up else None


def _escort(sim, sent: list[str], t: float) -> None:
    """A relay still on its plan that serves a UAV just sent home (or held) leaves its plan to
    stay with the UAVs it serves (EscortReference) and goes home once they have all landed:
    when every airborne one is off its plan (its planned track followed where they were meant
    to be), or when its planned track would lose one of them before it is in the base area
    (checked on the return's reference; a held UAV has already lost it). A relay whose plan
    keeps them all in range stays on it."""
    for r, U in sorted(sim.uavs.items()):
        if sim.roles.get(r) != "relay" or U.mode != "plan" or not U.airborne:
            continue
        served = served_by(sim, r)
        up = [u for u in served if sim.uavs[u].airborne]
        if not any(u in sent for u in served):
            continue
        on_plan = [u for u in up if sim.uavs[u].mode == "plan"]
        off = [u for u in up if sim.uavs[u].mode != "plan"]
        if on_plan and _plan_keeps(sim, r, off, t):
            continue  # its planned track still serves them all
        U.mode, U.ref = "escort", EscortReference(sim, r, served)
        reason = "the UAVs it serves were sent home"
        if on_plan:
            reason = f"its planned track would lose {', '.join(off)} on the way home"
        sim.decision(t, "relay_escort", uavs=[r], serving=served, reason=reason)


def _link_m(sim, u: str, relay: str) -> float:
    """The tightest link the monitor holds u to that this relay can meet."""
    ms = [ln.max_m for ln in sim.monitor.links if ln.a == u and ln.b in (relay, "@relay")]
    return min(ms, default=sim.lim.relay_link_m)


def _plan_keeps(sim, relay: str, off: list[str], t: float) -> bool:
    """Does the relay's reference (its planned track, or its way home) keep every UAV of `off`
    within its link less the tracking margin (less what a sampling step can hide) until it is
    down or in the base area?"""
    lim, ref = sim.lim, sim.uavs[relay].ref
    step_m = 2 * lim.cruise_speed_mps * PREDICT_DT_S / 2  # the gap moves at most 2 x cruise
    for u in off:
        X = sim.uavs[u]
        if X.mode != "return":
            return False  # held: out of range already
        bound = _link_m(sim, u, relay) - lim.tracking_margin_m - step_m
        n = max(0, math.ceil((X.ref.end_s - t) / PREDICT_DT_S))
        for k in range(n + 1):
            tk = t + k * PREDICT_DT_S
            p = X.ref.at(tk)[0]
            if p[2] <= AIRBORNE_M or not sim.monitor.outside_base(p):
                continue
            q = ref.at(tk)[0]
            if q[2] <= AIRBORNE_M or math.dist(p, q) > bound:
                return False
    return True


def _keep_together(sim, esc, t: float, S) -> None:
    """An escort that still serves UAVs on their plan: once one relay can no longer keep them
    all and the returning ones (ESCORT_ROOM_M), the ones on their plan return too, together."""
    on_plan = [u for u in esc.airborne() if sim.uavs[u].mode == "plan"]
    if not on_plan:
        return
    g = esc.goal()
    lim = sim.lim
    for u in esc.airborne():
        p = sim.last_state[u][0]
        room = _link_m(sim, u, esc.relay) - lim.tracking_margin_m - ESCORT_ROOM_M
        if sim.monitor.outside_base(p) and math.dist((*g, esc.z), p) > room:
            send_home(sim, on_plan, t, S,
                      f"too far from the UAVs {esc.relay} escorts home: returning together")  # fmt: skip
            return


class EscortReference:
    """Over the mean position of the airborne served UAVs, those sent home and those still on
    their plan (read from the simulation's last state), at the relay's altitude, kept inside
    the base link's reach; at most cruise speed."""

    def __init__(self, sim, relay: str, served: list[str]) -> None:
        self.sim, self.relay, self.served = sim, relay, served
        self.end_s = math.inf
        self.z = sim.last_state[relay][0][2]

    def airborne(self) -> list[str]:
        return [u for u in self.served if self.sim.uavs[u].airborne]

    def goal(self) -> tuple[float, float]:
        """Where the relay is going: the mean (x, y) of the served UAVs outside the base area
        (inside it they need no link: with none out it holds where it is), inside the base
        link's reach, out of the announced wind zones, and never over another airborne UAV
        (standoff_m: a served UAV's landing descent or a return's climb would pass through it,
        nine seed 20: UAV1 landed through its escort UAV3, CRF-E302)."""
        sim = self.sim
        ups = [u for u in self.airborne() if sim.monitor.outside_base(sim.last_state[u][0])]
        if not ups:
            p = sim.last_state[self.relay][0]
            return self._clear(p[0], p[1])
        gx = sum(sim.last_state[u][0][0] for u in ups) / len(ups)
        gy = sum(sim.last_state[u][0][1] for u in ups) / len(ups)
        bx, by = sim.view.base[0], sim.view.base[1]
        reach = max(0.0, sim.lim.relay_base_m - REACH_ROOM_M)  # the lowering's room
        d = math.hypot(gx - bx, gy - by)
        if d > reach:
            gx, gy = bx + (gx - bx) * reach / d, by + (gy - by) * reach / d
        lim, rules = sim.lim, sim.monitor.rules
        wind_m = float(getattr(getattr(rules, "wind", None), "margin_m", 0.0) or 0.0)
        for w in sim.view.wind_zones:  # not into an announced zone at its altitude
            disc = wind_disc(w, self.z, wind_m + lim.tracking_margin_m)
            known = w.known_at_start or w.zone_id in sim.alerted
            if known and disc is not None and math.dist((gx, gy), disc.center) < disc.radius:
                gx, gy = out_of_disc(disc, (gx, gy), 2.0)
        return self._clear(gx, gy)

    def standoff_m(self) -> float:
        """The horizontal room kept from other airborne UAVs: the collision limit plus both
        tracking margins plus what the escort lags in a second at cruise."""
        lim = self.sim.lim
        limit = max(lim.collision_distance_m, 2 * lim.airframe_radius_m)
        return limit + 2 * lim.tracking_margin_m + lim.cruise_speed_mps

    def _clear(self, gx: float, gy: float) -> tuple[float, float]:
        """(gx, gy) moved out of the standoff circle of every other airborne UAV, towards the
        side the escort is on (a few passes; the nearest UAVs first)."""
        sim, room = self.sim, self.standoff_m()
        me = sim.last_state[self.relay][0]
        others = [sim.last_state[u][0] for u, X in sorted(sim.uavs.items())
                  if u != self.relay and X.airborne]  # fmt: skip
        for _ in range(3):
            moved = False
            for q in sorted(others, key=lambda q: math.hypot(q[0] - gx, q[1] - gy)):
                d = math.hypot(gx - q[0], gy - q[1])
                if d >= room:
                    continue
                if d > 1e-6:
                    ux, uy = (gx - q[0]) / d, (gy - q[1]) / d
                else:  # right over it: back towards the escort (else any fixed side)
                    dm = math.hypot(me[0] - q[0], me[1] - q[1])
                    ux, uy = ((me[0] - q[0]) / dm, (me[1] - q[1]) / dm) if dm > 1e-6 else (1, 0)
                gx, gy, moved = q[0] + ux * room, q[1] + uy * room, True
            if not moved:
                break
        return gx, gy

    def at(self, t_s: float):
        sim, lim = self.sim, self.sim.lim
        p = sim.last_state[self.relay][0]
        if not self.airborne():
            return (p[0], p[1], self.z), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        gx, gy = self.goal()
        dx, dy = gx - p[0], gy - p[1]
        dist = math.hypot(dx, dy)
        if dist < 1e-6:
            return (p[0], p[1], self.z), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
        ux, uy = dx / dist, dy / dist
        speed = min(lim.cruise_speed_mps, 0.5 * dist)  # slow down near the goal
        lead = min(dist, speed)  # aim one second ahead on the way
        goal = (p[0] + ux * lead, p[1] + uy * lead, self.z)
        return goal, (ux * speed, uy * speed, 0.0), (0.0, 0.0, 0.0)

    def sensor_at(self, t_s: float) -> str:
        return "off"


def _cancel_launches(sim, t: float) -> None:
    """The confirmed plan no longer holds: a UAV that has not taken off yet stays on its pad
    (its work may rest on what the returning UAVs were to do, such as mapping)."""
    kept = []
    for u, U in sorted(sim.uavs.items()):
        if U.mode == "plan" and not U.took_off:
            U.mode, U.ref = "grounded", HoldReference(tuple(sim.view.pads[u]), end_s=t)
            kept.append(u)
    if kept:
        sim.decision(t, "launch_cancelled", uavs=kept, reason="a failsafe return changed the plan")


def _way_home(sim, pad):
    """way(stop_xy, z): the corners of a route home at z around the wind zones announced so far
    and the program's avoided regions (their margins plus the tracking margin), leaving a zone
    the stop point is inside first; straight home when no route exists (getting home beats
    staying out there)."""
    lim, rules = sim.lim, sim.monitor.rules
    zones = [z for z in sim.view.wind_zones if z.known_at_start or z.zone_id in sim.alerted]
    wind_m = float(getattr(getattr(rules, "wind", None), "margin_m", 0.0) or 0.0)
    avoids = [(a.region, a.margin_m + lim.tracking_margin_m)
              for a in (getattr(rules, "avoids", ()) or ())]  # fmt: skip
    bounds = (*sim.view.area_min[:2], *sim.view.area_max[:2])

    def way(q, z: float) -> list:
        discs = [wind_disc(w, z, wind_m + lim.tracking_margin_m) for w in zones]
        avoid = avoids + [(d, 0.0) for d in discs if d is not None]
        if not avoid:
            return []
        out = []
        for d in discs:  # inside a zone (not live yet, or it would be too late): leave it first
            if d is not None and math.dist(q, d.center) < d.radius:
                out.append(out_of_disc(d, q, 2.0))
                q = out[-1]
        res = routing.route(q, pad[:2], z, [], avoid, 0.0, bounds)
        return out + ([tuple(v) for v in res.points[1:-1]] if res.points else [])

    return way
