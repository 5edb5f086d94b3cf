"""WARNINGS.txt for an autopilot export: what the per-vehicle missions cannot carry of the
verified plan, said plainly, with this plan's own numbers."""

from __future__ import annotations

from pathlib import Path

from runtime.params import Limits
from runtime.qgc_fence import known_hazards, split_hazards
from verifier.plan import Plan


def warnings_for(plan: Plan, view, docs: dict[str, dict], limits: Limits, out: Path) -> list[str]:
    """One line per warning (the first says what the file is)."""
    from runtime.qgc import CMD_DELAY, CMD_LOITER_TIME, EXPORT_TOL_M, MANY_ITEMS

    lines = [
        f"WARNING: these .plan files are {len(docs)} separate autopilot missions for plan "
        f"{plan.mission!r} ({plan.digest()}) on scene {view.name!r}. Each autopilot flies its "
        "own items in order and knows nothing of the other vehicles.",
        "- Coordination between vehicles is not on board: the verified links (the relay's "
        "cover), the separation between UAVs and the relay's moving station hold only while "
        "every vehicle keeps its planned times; nothing checks them in flight.",
        "- Start every mission at the same moment (plan time 0): delays, holds and speeds count "
        "from each vehicle's own start; a late start or a slow leg shifts everything after it "
        "on that vehicle only.",
    ]
    for uid, doc in docs.items():
        items = doc["mission"]["items"]
        delays = [it["params"][0] for it in items if it["command"] == CMD_DELAY]
        holds = [it["params"][0] for it in items if it["command"] == CMD_LOITER_TIME]
        later = sorted(
            (w.start_s, name) for name, w in plan.tasks.items() if w.uav == uid and w.start_s > 0
        )
        if delays or holds or later:
            parts = []
            if delays:
                parts.append(f"waits {sum(delays):.1f} s on its pad before take-off")
            if holds:
                parts.append(f"holds {len(holds)} time(s) in the air ({sum(holds):.1f} s)")
            if later:
                parts.append(
                    "starts "
                    + ", ".join(f"{n} at {t:.1f} s" for t, n in later[:6])
                    + (" ..." if len(later) > 6 else "")
                )
            lines.append(
                f"- {uid}: waits became fixed times: it "
                + "; ".join(parts)
                + ". A wait on an event (`after UAV's task.done`) does not wait for the event "
                "itself: if the other UAV is late, this one goes anyway."
            )
        prov = sum(w.provisional for w in plan.uavs[uid].waypoints)
        if prov:
            lines.append(
                f"- {uid}: {prov} provisional segment(s) are flown as planned; the runtime would "
                "re-route them once mapping has revealed the ground, the autopilot cannot."
            )
        crossed = split_hazards(view, plan.uavs[uid], limits.airframe_radius_m)[1]
        if crossed:
            lines.append(
                f"- {uid}: not fenced, because its verified track passes over or beside them at "
                "a safe height or time and a fence holds at all heights and times: "
                + ", ".join(h.hazard_id for h in crossed)
                + "."
            )
        if len(items) > MANY_ITEMS:
            lines.append(
                f"- {uid}: {len(items)} mission items; check that the autopilot stores that many."
            )
    lines += [f"- {note}." for note in known_hazards(view, limits.airframe_radius_m)[1]]
    lines += [
        "- Obstacles not known before flight are not fenced: the runtime learns them by mapping.",
        f"- The ceiling ({view.ceiling_m:.0f} m) is not part of a QGC fence: set the autopilot's "
        "altitude limit (ArduPilot FENCE_ALT_MAX, PX4 GF_MAX_VER_DIST).",
        "- Climb and descent speeds are DO_CHANGE_SPEED types 2 and 3 (ArduPilot); PX4 takes "
        "them from MPC_Z_VEL_MAX_UP/DN, MPC_TKO_SPEED and MPC_LAND_SPEED instead.",
        f"- The items follow the verified plan within {EXPORT_TOL_M:.1f} m at every instant, of "
        f"the {limits.tracking_margin_m:.0f} m tracking margin the verifier allowed; the rest is "
        "the autopilot's tracking. In-flight refinement, re-planning and failsafe routing are "
        "not on board: a failsafe is the autopilot's own (return to the rally point).",
    ]
    if out.is_dir():
        stale = sorted(p.name for p in out.glob("*.plan") if p.stem not in docs)
        if stale:
            lines.append(
                f"- {out} also holds {', '.join(stale[:5])}"
                + (" ..." if len(stale) > 5 else "")
                + " from another export: not part of this plan."
            )
    return lines
