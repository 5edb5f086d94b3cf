"""Failsafes: link lost beyond a grace time -> hold, then return; endurance reserve -> return;
abort -> every UAV home. Each is a decision in the trace."""

from __future__ import annotations

from runtime.schedule import BrakeThen, HoldReference, return_home


def failsafes(sim, u: str, U, t: float, S) -> None:
    """Apply the failsafes to UAV u at t (S: the true states)."""
    lim, st = sim.lim, sim.st
    if U.mode in ("return", "landed"):
        return
    if U.airborne and U.flown_s >= lim.usable_endurance_s:
        send_home(sim, [u], t, S, "endurance reserve reached")
        return
    if U.mode == "plan" and t >= U.blocked_from_s:
        send_home(sim, [u], t, S, "provisional leg blocked by revealed obstacles, no refined plan")
        return
    ok = sim.monitor.link_ok.get(u, True)
    if ok or not U.airborne:
        U.link_bad_since = None
    elif U.link_bad_since is None:
        U.link_bad_since = t
    if U.mode == "plan" and U.link_bad_since is not None and t - U.link_bad_since > st.link_grace_s:
        U.mode, U.hold_since = "hold", t
        U.ref = BrakeThen(
            t, S[u][0], S[u][2], sim.lim.horizontal_accel_mps2, lambda _t, q: HoldReference(q)
        )
        sim.decision(
            t, "failsafe_hold", uavs=[u], reason=f"link lost for more than {st.link_grace_s:g} s"
        )
    elif U.mode == "hold" and U.hold_since is not None and t - U.hold_since > st.link_hold_s:
        send_home(sim, [u], t, S, "link not restored while holding")


def send_home(sim, uids: list[str], t: float, S, reason: str) -> None:
    """Brake, climb to the transit altitude, fly home and land (airborne UAVs not already going)."""
    sent = []
    for u in uids:
        U = sim.uavs[u]
        if U.mode in ("return", "landed") or not U.airborne:
            continue
        pad = sim.view.pads[u]
        U.mode = "return"
        U.ref = return_home(t, S[u][0], pad, sim.lim.safe_transit_altitude_m, sim.lim, S[u][2])
        sent.append(u)
    if sent:
        sim.decision(t, "failsafe_return", uavs=sent, reason=reason)
