"""Issue 18: the runtime at N UAVs. The six-UAV two-team mission of test_fleet_links and the
nine-UAV strips mission (crf_compiler.bench.fleet_mission) flown in MuJoCo with 6 and 9
quadrotors: clean and deterministic; a near miss seen by the monitor only where the verifier
predicted it, with the same episodes from the sort-and-sweep broad phase as from all pairs;
each relay escorting its own team; plots, plan views and the autopilot export of every UAV."""

from __future__ import annotations

import functools
import json
import math

import pytest

from crf_compiler.bench.fleet_mission import NINE_ROLES, NINE_SEED, nine_mission
from knowledge_base.generator import generate_scene
from knowledge_base.kb import load_kb
from runtime import simulate
from runtime.colours import fleet_colours
from runtime.gate import Verification
from runtime.monitor import Monitor
from runtime.planview import plan_png
from runtime.plots import write_plots
from runtime.proximity import all_pairs, close_pairs
from runtime.qgc import enu_to_geodetic, export_qgc
from runtime.scene_view import scene_view
from tests.verifier import test_fleet_links as fl
from verifier import verify
from verifier.inflight.refine import make_refiner
from verifier.plan import AIRBORNE_M

kb6, scene6 = fl.kb6, fl.scene6  # the six-UAV KB and scene fixtures
NEAR = fl.mission(("separation >= 15 m",), relay1="relay UAV1, UAV2, UAV5 altitude 100 m",
                  relay2="relay UAV4 altitude 110 m", uav5=("goto (150, 360) altitude 70 m",))  # fmt: skip


@pytest.fixture(scope="module")
def six(kb6, scene6):
    v = verify(fl.mission(), "two.crf", scene6, kb6)
    assert v.verdict == "valid", [d.message for d in v.diagnostics if d.is_error]
    return v, simulate(v.plan, scene6, kb6, seed=7, verification=v)


def _states(res) -> list[dict]:
    return [e for e in res.trace_events if e["kind"] == "state"]


def test_six_uavs_fly_the_two_team_mission_clean(six, kb6, scene6):
    v, res = six
    m = res.metrics
    assert m["success"] and m["violations"] == [] and m["failsafes"] == 0
    assert sorted(m["flight_time_s"]) == [f"UAV{i}" for i in range(1, 7)]
    assert all(m["flight_time_s"][u] > 0 for u in v.plan.uavs)  # every quadrotor flew
    assert max(m["max_tracking_error_m"].values()) < kb6.limits.tracking_margin_m
    assert m["mission_time_s"] == pytest.approx(v.plan.duration_s, abs=5.0)
    again = simulate(v.plan, scene6, kb6, seed=7, verification=v)
    assert again.trace_events == res.trace_events  # the same seed: the same trace, to the byte


def test_plots_and_plan_view_of_six_uavs(six, scene6, tmp_path):
    v, res = six
    files = write_plots(res, tmp_path) + [plan_png(v.plan, scene6, tmp_path / "plan.png")]
    assert all(f.stat().st_size > 10_000 for f in files)


def test_every_uav_has_a_distinct_colour_by_role():
    nine = fleet_colours(NINE_ROLES)
    assert len(set(nine.values())) == 9
    assert [nine[u] for u in ("UAV1", "UAV2", "UAV3")] == ["#1f77b4", "#d62728", "#2ca02c"]
    # the same UAV keeps its colour in the paper's fleet, the six and the nine
    six = fleet_colours({u: r for u, r in NINE_ROLES.items() if int(u[3:]) <= 6})
    assert all(six[u] == nine[u] for u in six)
    many = fleet_colours({f"UAV{i}": ("searcher" if i % 2 else "") for i in range(1, 31)})
    assert len(set(many.values())) == 30
    assert fleet_colours({"UAV10": "relay", "UAV9": "relay"}) == {"UAV9": "#2ca02c",
                                                                  "UAV10": "#98df8a"}  # fmt: skip


def test_qgc_export_of_six_uavs(six, kb6, scene6, tmp_path):
    v, _ = six
    record = Verification(v.verdict, v.plan.digest(), v.rules)
    files = export_qgc(v.plan, scene6, tmp_path, record, kb6).files
    assert [f.name for f in files] == [f"UAV{i}.plan" for i in range(1, 7)] + ["WARNINGS.txt"]
    view = scene_view(scene6)
    for f in files[:-1]:
        home = json.loads(f.read_text())["mission"]["plannedHomePosition"]
        pad = view.pads[f.stem]
        lat, lon = enu_to_geodetic(pad[0], pad[1], view.geo_origin)
        assert home[:2] == [round(lat, 8), round(lon, 8)]


def _replay(res, rules, pairs) -> list[dict]:
    """The flown states (1 Hz) through a fresh monitor using the given pair broad phase."""
    mon = Monitor(res.view, res.limits, res.roles, res.ground, rules, pairs=pairs)
    for e in _states(res):
        t = e["t_s"]
        pos = {u: tuple(s["p"]) for u, s in e["uavs"].items()}
        winds = [z for z in res.view.wind_zones if z.active_s <= t]
        mon.tick(t, pos, {u: p[2] > AIRBORNE_M for u, p in pos.items()}, winds)
    mon.close(_states(res)[-1]["t_s"])
    return [x.to_json() for x in mon.violations]


def test_a_near_miss_flown_is_where_the_verifier_said_and_the_broad_phase_sees_all(kb6, scene6):
    """UAV5 holds 10 m from UAV2 with `separation >= 15 m`: the verifier's CRF-E302 windows
    (15 m plus the tracking margins) hold every episode the monitor sees in flight; replayed,
    sort-and-sweep and all pairs give the same episodes."""
    v = verify(NEAR, "near.crf", scene6, kb6)
    windows: dict[tuple, list] = {}
    for d in v.diagnostics:
        if d.code == "CRF-E302":
            windows.setdefault(tuple(sorted(d.counterexample.positions)), []).append(d)
    assert ("UAV2", "UAV5") in windows and {d.code for d in v.diagnostics if d.is_error} == {
        "CRF-E302"
    }
    res = simulate(v.plan, scene6, kb6, verification=v, allow_invalid=True)
    seen = [x for x in res.metrics["violations"] if x["code"] == "CRF-E302"]
    pairs = {tuple(sorted((x["uav"], x["message"].split()[2]))) for x in seen}
    assert ("UAV2", "UAV5") in pairs and pairs <= set(windows)
    for x in seen:
        pair = tuple(sorted((x["uav"], x["message"].split()[2])))
        lo, hi = x["t_s"], x["end_s"]
        assert any(
            d.counterexample.window_s[0] <= lo and hi <= d.counterexample.window_s[1] + 0.2
            for d in windows[pair]
        ), (x, [d.counterexample.window_s for d in windows[pair]])
    swept = _replay(res, v.rules, close_pairs)
    assert [x for x in swept if x["code"] == "CRF-E302"]
    assert swept == _replay(res, v.rules, all_pairs)


def test_sort_and_sweep_returns_the_pairs_within_reach():
    pos = {"UAV1": (0.0, 0.0, 50.0), "UAV2": (6.0, 0.0, 50.0), "UAV3": (6.0, 6.5, 50.0),
           "UAV4": (-3.0, 0.0, 58.0), "UAV10": (0.0, 0.5, 50.0)}  # fmt: skip
    ids = list(pos)
    found = close_pairs(pos, ids, 7.0)
    assert found == sorted(found)
    within = [(a, b) for a, b in all_pairs(pos, ids, 7.0)
              if max(abs(p - q) for p, q in zip(pos[a], pos[b], strict=True)) <= 7.0]  # fmt: skip
    assert found == within and ("UAV1", "UAV4") not in found  # 8 m apart in altitude


@functools.cache
def nine(seed: int):
    """The `nine` KB, generate_scene(seed) with nine pads, the strips mission, its verification."""
    kb = load_kb(fleet="nine")
    scene = generate_scene(seed, list(NINE_ROLES))
    text = nine_mission(scene)
    v = verify(text, "nine.crf", scene, kb)
    assert v.verdict == "valid", [d.message for d in v.diagnostics if d.is_error]
    return kb, scene, text, v


def _decisions(res, kind: str) -> list[dict]:
    return [e for e in res.trace_events if e["kind"] == "decision" and e["type"] == kind]


def test_nine_uavs_unrefined_each_relay_escorts_its_own_team():
    """Without refinement a searcher whose provisional leg mapping blocks goes home (on scene 0:
    UAV2, UAV5, UAV7); its own team's relay (the one whose `relay` action lists it) escorts it
    (UAV3 at once, UAV1 has landed; UAV6 at once too, with UAV7 still on its plan: UAV6's
    planned track would lose UAV5 on the way home), while UAV9 keeps following UAV8."""
    kb, scene, _, v = nine(0)
    res = simulate(v.plan, scene, kb, verification=v)
    assert res.metrics["violations"] == []
    teams = {r: sorted(u for rr, u in v.rules.relay_serves if rr == r) for r in ("UAV3", "UAV6")}
    assert teams == {"UAV3": ["UAV1", "UAV2"], "UAV6": ["UAV5", "UAV7"]}
    sent = {u: e["t_s"] for e in _decisions(res, "failsafe_return") for u in e["uavs"]}
    assert {"UAV2", "UAV5", "UAV7"} <= set(sent) and "UAV8" not in sent
    escorts = {e["uavs"][0]: e for e in _decisions(res, "relay_escort")}
    assert sorted(escorts) == ["UAV3", "UAV6"]
    assert escorts["UAV3"]["serving"] == teams["UAV3"] and escorts["UAV3"]["t_s"] == sent["UAV2"]
    assert escorts["UAV6"]["serving"] == teams["UAV6"]
    assert escorts["UAV6"]["t_s"] == sent["UAV5"] and "lose UAV5" in escorts["UAV6"]["reason"]
    assert "UAV9" not in sent and _landed_by(res, "UAV8", math.inf)


def _landed_by(res, uav: str, t: float) -> bool:
    return any(e["type"] == "landed" and e["uav"] == uav and e["t_s"] <= t
               for e in res.trace_events if e["kind"] == "event")  # fmt: skip


@pytest.mark.slow
def test_nine_uavs_fly_the_strips_mission_with_refinement():
    kb, scene, text, v = nine(NINE_SEED)
    res = simulate(
        v.plan, scene, kb, verification=v, refine=make_refiner(text, "nine.crf", scene, kb)
    )
    m = res.metrics
    assert m["success"] and m["violations"] == [] and m["failsafes"] == 0 and m["replans"] >= 1
    assert all(m["flight_time_s"][u] > 0 for u in NINE_ROLES)
    assert all(not math.isnan(x) for x in m["max_tracking_error_m"].values())


@pytest.mark.slow
def test_a_relay_whose_team_stays_on_the_ground_goes_home():
    """Scene 2 without refinement: a wind alert sends relay UAV3 home and every searcher's
    launch is cancelled; UAV6 (its team UAV5, UAV7 on their pads) goes home at once, UAV9 when
    its mapper UAV4 has landed (UAV8 on its pad), instead of following no one to the end."""
    kb, scene, _, v = nine(NINE_SEED)
    res = simulate(v.plan, scene, kb, verification=v)
    assert res.metrics["violations"] == []
    (cancel,) = _decisions(res, "launch_cancelled")
    assert cancel["uavs"] == ["UAV2", "UAV5", "UAV7", "UAV8"]
    home = {e["uavs"][0]: e["t_s"] for e in _decisions(res, "failsafe_return")
            if e["reason"].startswith("the UAVs it serves have landed")}  # fmt: skip
    landed4 = next(e["t_s"] for e in res.trace_events if e.get("type") == "landed"
                   and e["uav"] == "UAV4")  # fmt: skip
    assert sorted(home) == ["UAV6", "UAV9"]
    assert home["UAV6"] - cancel["t_s"] < 0.1 and home["UAV9"] == landed4
