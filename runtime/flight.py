"""runtime.simulate: fly a verified plan in MuJoCo with sensors, wind, the online monitor,
failsafes and replanning hooks; return metrics and a trace."""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from runtime.control import QuadController
from runtime.failsafe import failsafes, send_home
from runtime.gate import Verification, admit
from runtime.metrics import CoverageTracker, build_metrics, objectives
from runtime.monitor import Monitor, Violation
from runtime.params import Limits, SimSettings, limits_from_kb
from runtime.replan import RefineEvent, WorldKnowledge, check_provisional, wind_alert
from runtime.scene_view import SceneView, scene_view
from runtime.schedule import (
    compile_schedules,
)
from runtime.sensors import GroundMap, InfraredCamera, MappingCamera
from runtime.world import INERTIA_KGM2, World, build_world
from verifier.geometry.coverage import scan_altitudes, sensor_segments
from verifier.plan import AIRBORNE_M, Plan

log = logging.getLogger(__name__)


@dataclass(slots=True)
class SimResult:
    """Outcome of a simulation: metrics.json's document, the trace lines, and data for plots."""

    metrics: dict
    trace_events: list[dict]
    marks: list[str]
    view: SceneView
    coverage: CoverageTracker
    ground: GroundMap
    limits: Limits
    roles: dict[str, str]
    scene: Any = None


@dataclass(slots=True)
class _Uav:
    uid: str
    ref: Any
    mode: str = "plan"  # plan | hold | return | landed | grounded (launch cancelled) | escort
    flown_s: float = 0.0
    airborne: bool = False
    took_off: bool = False
    landed_s: float = 0.0
    link_bad_since: float | None = None
    hold_since: float | None = None
    blocked_from_s: float = math.inf
    max_err_m: float = 0.0
    parked: bool = False
    sensor: str = "off"


@dataclass(slots=True)
class _Sim:
    plan: Plan
    view: SceneView
    lim: Limits
    st: SimSettings
    seed: int
    replan: bool
    refine: Callable | None
    allow_invalid: bool
    world: World
    roles: dict[str, str]
    uavs: dict[str, _Uav]
    ground: GroundMap
    cam: MappingCamera
    ir: InfraredCamera
    cov: CoverageTracker
    monitor: Monitor
    rng: np.random.Generator
    trace: list[dict] = field(default_factory=list)
    replans: int = 0
    alerted: list[str] = field(default_factory=list)
    reported: set = field(default_factory=set)
    gust: dict[str, float] = field(default_factory=dict)
    sensors_used: set = field(default_factory=set)
    scene: Any = None
    digest: str = ""
    last_state: dict = field(default_factory=dict)  # the true states of this control step
    new_program: Callable | None = None  # the planner's hook for a new program in flight
    approve: Callable | None = None  # who confirms it: the operator or a logged policy

    # -- trace -------------------------------------------------------------
    def event(self, t_s: float, type_: str, **kw) -> None:
        self.trace.append({"kind": "event", "t_s": round(t_s, 3), "type": type_, **kw})

    def decision(self, t_s: float, type_: str, **kw) -> None:
        self.trace.append({"kind": "decision", "t_s": round(t_s, 3), "type": type_, **kw})


def _roles(plan: Plan, lim: Limits) -> dict[str, str]:
    return {u: (tr.role or lim.roles.get(u, "")) for u, tr in plan.uavs.items()}


def _setup(plan, scene, kb, seed, replan, refine, allow_invalid, settings, rules) -> _Sim:
    view = scene_view(scene)
    lim = limits_from_kb(kb)
    st = settings or SimSettings()
    st.control_substeps()
    ids = sorted(plan.uavs)
    world = build_world(view, st, ids)
    rng = np.random.default_rng(seed)
    ground = GroundMap(view, st.map_cell_m, lim.base_area_radius_m)
    roles = _roles(plan, lim)
    sim = _Sim(
        plan=plan,
        view=view,
        lim=lim,
        st=st,
        seed=seed,
        replan=replan,
        refine=refine,
        allow_invalid=allow_invalid,
        world=world,
        roles=roles,
        uavs={u: _Uav(u, ref) for u, (ref, _) in compile_schedules(plan).items()},
        ground=ground,
        cam=MappingCamera(ground, lim.footprint_ratio),
        ir=InfraredCamera(world, view, lim.detection_threshold, lim.footprint_ratio),
        cov=CoverageTracker(view, st.coverage_cell_m, lim.footprint_ratio),
        monitor=Monitor(view, lim, roles, ground, rules),
        rng=rng,
    )
    sim.gust = {z.zone_id: 1.0 for z in view.wind_zones}
    return sim


def simulate(
    plan: Plan,
    scene: Any,
    kb: Any = None,
    *,
    seed: int = 0,
    replan: bool = True,
    refine: Callable | None = None,
    allow_invalid: bool = False,
    verification: Any = None,
    abort_s: float | None = None,
    settings: SimSettings | None = None,
    new_program: Callable | None = None,
    approve: Callable | None = None,
) -> SimResult:
    """Fly `plan` over `scene` with the knowledge base's numbers.

    The plan flies only with a `verification` record saying valid for plan.digest(); with
    allow_invalid=True anything flies and every output is marked. `refine(event, knowledge)`
    may return a refined verified plan (a (plan, verification) pair or an object with .plan and
    .report) or None; `replan=False` ignores wind alerts. When there is no refinement,
    `new_program(event, knowledge)` may offer a ProgramChange (a new program from the planner);
    it flies only if `approve(change)` returns (True, who) - the operator, or an auto-approve
    policy in unattended runs - and both answers are logged. `abort_s` sends every UAV home.
    """
    ver, marks = admit(plan, verification, allow_invalid)  # hashes the plan once
    rules = ver.rules if isinstance(ver, Verification) else None
    sim = _setup(plan, scene, kb, seed, replan, refine, allow_invalid, settings, rules)
    sim.scene, sim.new_program, sim.approve = scene, new_program, approve
    sim.digest = ver.plan_digest if ver is not None and not marks else plan.digest()
    sim.trace.append(
        {
            "kind": "header",
            "format": "crf-trace/1",
            "mission": plan.mission,
            "scene": sim.view.name,
            "plan_digest": sim.digest,
            "seed": seed,
            "verified": not marks,
            "marks": marks,
            "replan": replan,
        }
    )
    t_end = _run(sim, abort_s)
    return _finish(sim, t_end, marks)


def _state(sim: _Sim):
    d, w = sim.world.data, sim.world
    qp, qv = d.qpos.tolist(), d.qvel.tolist()
    rest = w.rest_height_m
    out = {}
    for u, h in w.uavs.items():
        a, b = h.qpos_adr, h.qvel_adr
        out[u] = (
            (qp[a], qp[a + 1], qp[a + 2] - rest),
            tuple(qp[a + 3 : a + 7]),
            (qv[b], qv[b + 1], qv[b + 2]),
            (qv[b + 3], qv[b + 4], qv[b + 5]),
        )
    return out


def _run(sim: _Sim, abort_s: float | None) -> float:
    st, w = sim.st, sim.world
    n_sub = st.control_substeps()
    dt_c = n_sub * st.physics_dt_s
    ctl = QuadController(st.mass_kg, INERTIA_KGM2, st.drag_coef_kg_per_m)
    every_mon, every_sen = st.every(st.monitor_rate_hz), st.every(st.sensor_rate_hz)
    every_map, every_state = st.every(st.mapping_rate_hz), st.every(st.state_trace_rate_hz)
    every_cov = st.every(st.coverage_rate_hz)
    horizon = sim.plan.duration_s + st.end_slack_s
    uav_of_geom = {h.geom_id: u for u, h in w.uavs.items()}
    pending_alerts = sorted(sim.view.wind_zones, key=lambda z: z.alert_s)
    ctrl = w.data.ctrl
    xfrc = w.data.xfrc_applied
    rest = w.rest_height_m
    step = 0
    while True:
        t = step * dt_c
        S = sim.last_state = _state(sim)
        while pending_alerts and pending_alerts[0].alert_s <= t:
            wind_alert(sim, pending_alerts.pop(0), t, S)
        if abort_s is not None and t >= abort_s:
            send_home(sim, list(sim.uavs), t, S, "abort command")
            abort_s = None
        active = [z for z in sim.view.wind_zones if z.active_s <= t]
        for u, h in w.uavs.items():
            U = sim.uavs[u]
            p, q, v, om = S[u]
            pr, vr, ar = U.ref.at(t)
            i = h.act_thrust
            if pr[2] <= 0.05 and p[2] < AIRBORNE_M and vr[2] <= 0.0 and U.mode != "hold":
                ctrl[i : i + 4] = (0.0, 0.0, 0.0, 0.0)
                if not U.parked:
                    _park(w, h, True)
                    U.parked = True
            else:
                if U.parked:
                    _park(w, h, False)
                    U.parked = False
                ctrl[i : i + 4] = ctl.command(p, v, q, om, pr, vr, ar)
            if not U.parked:
                _air_force(sim, xfrc, h.body_id, p, v, active)
            U.airborne = p[2] > AIRBORNE_M
            if U.airborne:
                U.flown_s += dt_c
                U.took_off = True
                if U.mode == "plan":
                    e = math.dist(p, pr)
                    if e > U.max_err_m:
                        U.max_err_m = e
            if step % every_sen == 0:
                _sense(sim, u, U, p, t, step % every_map == 0, step % every_cov == 0)
        if w.data.ncon:
            sim.monitor.contacts(t, w, uav_of_geom)
        if step % every_mon == 0:
            _monitor(sim, S, t, active)
        if step % every_state == 0:
            _trace_state(sim, S, t)
            for z in sim.view.wind_zones:
                sim.gust[z.zone_id] = 1.0 + st.gust_fraction * float(sim.rng.uniform(-1, 1))
        if t >= horizon or all(_landed(sim.uavs[u], S[u], t) for u in sim.uavs):
            break
        mujoco.mj_step(w.model, w.data, n_sub)
        step += 1
    del rest
    return t


def _park(w: World, h, on: bool) -> None:
    """A UAV resting with motors off is held by its pad: no contacts to solve, its weight
    supported, at rest at its rest height. Unparked when its reference takes off."""
    m, d = w.model, w.data
    if on:
        a, b = h.qpos_adr, h.qvel_adr
        d.qpos[a + 2] = w.rest_height_m
        d.qpos[a + 3 : a + 7] = (1.0, 0.0, 0.0, 0.0)
        d.qvel[b : b + 6] = 0.0
    m.geom_contype[h.geom_id] = 0 if on else 1
    m.geom_conaffinity[h.geom_id] = 0 if on else 1
    # the pad's support: exactly the weight (set instead of the air force while parked)
    d.xfrc_applied[h.body_id, 0:3] = (0.0, 0.0, -m.opt.gravity[2] * m.body_mass[h.body_id])


def _landed(U: _Uav, s, t: float) -> bool:
    """On the ground with nothing left to fly."""
    p, _, v, _ = s
    return p[2] < AIRBORNE_M and abs(v[2]) < 0.2 and t >= U.ref.end_s


def _air_force(sim: _Sim, xfrc, bid: int, p, v, active) -> None:
    """Drag on the air-relative velocity; wind inside active zones (with seeded gusts)."""
    wx = wy = wz = 0.0
    for z in active:
        c = z.center
        if (p[0] - c[0]) ** 2 + (p[1] - c[1]) ** 2 + (p[2] - c[2]) ** 2 < z.radius_m * z.radius_m:
            gf = sim.gust[z.zone_id]
            wx, wy, wz = wx + gf * z.wind_mps[0], wy + gf * z.wind_mps[1], wz + gf * z.wind_mps[2]
    rx, ry, rz = wx - v[0], wy - v[1], wz - v[2]
    k = sim.st.drag_coef_kg_per_m * math.sqrt(rx * rx + ry * ry + rz * rz)
    xfrc[bid, 0:3] = (k * rx, k * ry, k * rz)


def _sense(sim: _Sim, u: str, U: _Uav, p, t: float, map_frame: bool, cov_frame: bool) -> None:
    sensor = U.ref.sensor_at(t) if U.mode == "plan" else "off"
    if cov_frame or sensor != U.sensor:
        sim.cov.update(u, sensor, p, t)
    # the mapping camera also takes a frame where it is switched on and off: the verifier maps
    # a scan's whole length, frames every 2 s alone missed its first and last stretch (seed 12)
    switched = (sensor == "scene") != (U.sensor == "scene")
    U.sensor = sensor
    if sensor != "off":
        sim.sensors_used.add(sensor)
    if sensor == "infrared":
        for sid in sim.ir.look(u, p, t):
            found = sim.ir.found[sid]
            sim.event(
                t,
                "survivor_detected",
                survivor=sid,
                uav=u,
                position=[round(c, 3) for c in found[2]],
                uav_position=[round(c, 2) for c in p],
            )
    if sensor != "scene" and not switched:
        sim.cam.last.pop(u, None)
    elif map_frame or switched:
        new = sim.cam.frame(u, p, t)
        if sensor != "scene":
            sim.cam.last.pop(u, None)
        sim.event(t, "map_update", uav=u, mapped_cells=sim.ground.raster.covered_cells)
        if new:
            sim.event(t, "obstacles_discovered", uav=u, obstacles=new)
        if sim.cam.raised is not None:
            check_provisional(sim, t, sim.cam.raised)


def _monitor(sim: _Sim, S, t: float, active) -> None:
    pos = {u: S[u][0] for u in S}
    air = {u: sim.uavs[u].airborne for u in S}
    before = len(sim.monitor.violations)
    segs = {
        u: U.ref.task_at(t) if U.mode == "plan" and hasattr(U.ref, "task_at") else (None, None)
        for u, U in sim.uavs.items()
    }
    sim.monitor.tick(t, pos, air, active, segs)
    for u, U in sim.uavs.items():
        sim.monitor.endurance(t, u, U.flown_s)
        failsafes(sim, u, U, t, S)
        if U.mode != "landed" and U.took_off and not U.airborne and t >= U.ref.end_s:
            U.mode, U.landed_s = "landed", t
            sim.event(t, "landed", uav=u, position=[round(c, 2) for c in pos[u]])
    for v in sim.monitor.violations[before:]:
        sim.trace.append({"kind": "violation", **v.to_json()})


def _trace_state(sim: _Sim, S, t: float) -> None:
    sim.trace.append(
        {
            "kind": "state",
            "t_s": round(t, 3),
            "uavs": {
                u: {
                    "p": [round(c, 2) for c in S[u][0]],
                    "v": [round(c, 2) for c in S[u][2]],
                    "mode": sim.uavs[u].mode,
                    "sensor": sim.uavs[u].ref.sensor_at(t) if sim.uavs[u].mode == "plan" else "off",
                }
                for u in sorted(S)
            },
        }
    )


def _finish(sim: _Sim, t_end: float, marks: list[str]) -> SimResult:
    sim.monitor.close(t_end)
    returned = {}
    for u, U in sim.uavs.items():
        p = _state(sim)[u][0]
        pad = sim.view.pads[u]
        returned[u] = (not U.airborne) and math.hypot(
            p[0] - pad[0], p[1] - pad[1]
        ) <= sim.lim.tracking_margin_m
    flown = [U.landed_s if U.mode == "landed" else t_end for U in sim.uavs.values() if U.took_off]
    extra = {
        "verified": not marks,
        "marks": marks,
        "plan_digest": sim.digest,
        "max_tracking_error_m": {u: round(U.max_err_m, 3) for u, U in sorted(sim.uavs.items())},
        "flight_time_s": {u: round(U.flown_s, 3) for u, U in sorted(sim.uavs.items())},
        "discovered_obstacles": sorted(sim.ground.discovered),
        "failsafes": sum(1 for e in sim.trace if e.get("type", "").startswith("failsafe")),
    }
    goals = objectives(sim.monitor.rules, sim.sensors_used, sim.lim.coverage_fraction)
    zones = [z for z in sim.view.wind_zones if z.known_at_start or z.zone_id in sim.alerted]
    excluded = {
        s: sim.cov.excluded_masks(
            sim.monitor.rules, zones, scan_altitudes(sensor_segments(sim.plan, s))
        )
        for s in {g[0] for g in goals}
    }
    metrics = build_metrics(
        cov=sim.cov,
        goals=goals,
        survivors_total=len(sim.view.survivors),
        found=sim.ir.found,
        violations=sim.monitor.violations,
        replans=sim.replans,
        seed=sim.seed,
        mission_time_s=max(flown, default=0.0),
        returned=returned,
        extra=extra,
        excluded=excluded,
    )
    sim.trace.append({"kind": "end", "t_s": round(t_end, 3), "success": metrics["success"]})
    return SimResult(
        metrics, sim.trace, marks, sim.view, sim.cov, sim.ground, sim.lim, sim.roles, sim.scene
    )


__all__ = ["RefineEvent", "SimResult", "Violation", "WorldKnowledge", "simulate"]
