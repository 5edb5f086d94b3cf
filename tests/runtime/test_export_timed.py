"""The timed QGroundControl export (issue 19): delays, holds and speed changes carry the plan's
timing; fences, rally point and warnings follow the QGC plan format; the exported items read
back give the verified positions and times within the tracking margin."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest

from knowledge_base.kb import load_kb
from runtime.params import limits_from_kb
from runtime.qgc import WGS84_A_M, WGS84_E2, export_qgc, qgc_plan
from runtime.scene_view import scene_view
from tests.support.runtime_plans import plan_of, scene, track, verified
from verifier.plan import UavTrack

MARGIN_M = limits_from_kb(load_kb()).tracking_margin_m


def _delayed(tr: UavTrack, delay_s: float) -> UavTrack:
    """The track taking off delay_s later: it waits on its pad first (as after `X.done`)."""
    shifted = tuple(dataclasses.replace(w, t_s=round(w.t_s + delay_s, 3)) for w in tr.waypoints)
    return dataclasses.replace(tr, waypoints=(tr.waypoints[0], *shifted))


def _two_speeds(uid, pad, alt):
    """Out at 4 m/s, on at 9 m/s, home at 6 m/s (a profile, not one cruise speed)."""
    from tests.support.runtime_plans import _Builder

    b = _Builder(pad)
    b.move((pad[0], pad[1], alt), 3.0, "off")
    for x, v in ((200, 4.0), (400, 9.0), (pad[0], 6.0)):
        b.move((x, pad[1], alt), v, "off")
    b.move((pad[0], pad[1], 0.0), 2.0, "off")
    return UavTrack(uid, "relay", tuple(b.wps))


@pytest.fixture
def sc():
    return scene(
        obstacles=[
            {"id": "obstacle-1", "kind": "box", "center": [600, 200], "size_m": [30, 20],
             "height_m": 32, "yaw_deg": 15, "label": "red roof", "known": True},
            {"id": "obstacle-2", "kind": "cylinder", "center": [300, -25], "radius_m": 6,
             "height_m": 20, "label": "water tower", "known": True},
            {"id": "obstacle-3", "kind": "cylinder", "center": [650, -150], "radius_m": 8,
             "height_m": 20},
        ],
        wind_zones=[{"id": "wind-1", "center": [750, -100, 40], "radius_m": 60,
                     "wind_mps": [12, -3, 0], "alert_s": 95, "active_s": 130}],
        known={"obstacles": False, "wind_zones": True},
        zone_center=(620, 0),
        zone_r=370,
    )  # fmt: skip


@pytest.fixture
def plan(sc):
    p = plan_of(
        track("UAV1", "inspector", (0, -25), 80.0, [(400, -25), (400, 100)], hover_s=20.0),
        _delayed(track("UAV2", "searcher", (0, 0), 40.0, [(300, 0)]), 816.8),
        _two_speeds("UAV3", (0, 25), 90.0),
    )
    return dataclasses.replace(p, hashes={"scene": sc.digest(), "kb": load_kb().digest()})


@pytest.fixture
def exported(plan, sc, tmp_path):
    res = export_qgc(plan, sc, tmp_path, verified(plan), load_kb())
    docs = {f.stem: json.loads(f.read_text()) for f in res.files if f.suffix == ".plan"}
    return res, docs


def _cmds(doc):
    return [i["command"] for i in doc["mission"]["items"]]


def test_takeoff_waits_for_the_planned_start(exported, plan):
    _, docs = exported
    items = docs["UAV2"]["mission"]["items"]
    assert items[0]["command"] == 93 and items[0]["frame"] == 2  # MAV_CMD_NAV_DELAY
    climb = next(w.t_s for w in plan.uavs["UAV2"].waypoints if w.p[2] > 0)
    assert items[0]["params"][0] == pytest.approx(climb - 0.25, abs=0.01)  # 816.8 s on the pad
    assert items[0]["params"][1:4] == [-1, -1, -1]  # no time of day
    assert _cmds(docs["UAV2"]).index(22) > 0 and 93 not in _cmds(docs["UAV1"])


def test_air_hold_is_a_timed_loiter(exported):
    _, docs = exported
    holds = [i for i in docs["UAV1"]["mission"]["items"] if i["command"] == 19]
    assert len(holds) == 1 and holds[0]["params"][0] == pytest.approx(20.0)
    assert holds[0]["frame"] == 3 and holds[0]["params"][6] == pytest.approx(80.0)


def test_speed_profile_becomes_speed_changes(exported):
    _, docs = exported
    ground = [
        i["params"][1]
        for i in docs["UAV3"]["mission"]["items"]
        if i["command"] == 178 and i["params"][0] == 1
    ]
    for v in (4.0, 9.0, 6.0):  # the three cruise legs, not one flat 9.5 m/s
        assert any(abs(g - v) < 0.05 for g in ground), ground
    assert all(0 < g <= 10.0 for g in ground)
    types = {i["params"][0] for i in docs["UAV3"]["mission"]["items"] if i["command"] == 178}
    assert types == {1, 2, 3}  # ground, climb and descent speeds


def test_rally_points_are_relative_to_home(exported, sc):
    _, docs = exported
    rally = docs["UAV1"]["rallyPoints"]
    assert rally["version"] == 2
    lat, lon, alt = rally["points"][0]
    assert alt == limits_from_kb(load_kb()).safe_transit_altitude_m  # not 400 m above the sea
    assert (lat, lon) == pytest.approx((sc.geo_origin.lat, sc.geo_origin.lon))
    assert docs["UAV1"]["mission"]["plannedHomePosition"][2] == pytest.approx(400.0)  # AMSL


def test_known_obstacles_and_wind_zones_are_exclusion_fences(exported):
    res, docs = exported
    fence = docs["UAV2"]["geoFence"]  # UAV2 flies y = 0: clear of every hazard
    assert fence["version"] == 2
    inc = [p for p in fence["polygons"] if p["inclusion"]]
    exc = [p for p in fence["polygons"] if not p["inclusion"]]
    assert len(inc) == 1 and len(exc) == 1 and len(exc[0]["polygon"]) == 4  # the known box
    radii = sorted(c["circle"]["radius"] for c in fence["circles"])
    assert radii == [6.5, 60.0]  # the known tower (+ airframe radius) and the known wind zone
    for c in fence["circles"]:
        assert c["inclusion"] is False and c["version"] == 1 and len(c["circle"]["center"]) == 2
    # UAV1 flies over the tower at 80 m: no fence it would breach, and the warning says so
    assert [c["circle"]["radius"] for c in docs["UAV1"]["geoFence"]["circles"]] == [60.0]
    text = "\n".join(res.warnings)
    assert "UAV1: not fenced" in text and "obstacle-2" in text
    assert "obstacle-3" not in text.split("not fenced")[1].split("\n")[0]  # hidden: not known


def test_warning_lists_what_a_vehicle_mission_cannot_express(exported, tmp_path):
    res, _ = exported
    note = (tmp_path / "WARNINGS.txt").read_text()
    assert note.splitlines() == res.warnings
    for words in ("Coordination between vehicles", "separation", "links", "same moment",
                  "UAV2: waits became fixed times", "816.", "ceiling"):  # fmt: skip
        assert words in note, words


def test_files_follow_the_documented_format(exported):
    _, docs = exported
    for doc in docs.values():
        assert doc["fileType"] == "Plan" and doc["version"] == 1
        m = doc["mission"]
        assert m["version"] == 2 and len(m["plannedHomePosition"]) == 3
        for n, it in enumerate(m["items"], 1):
            assert it["type"] == "SimpleItem" and it["doJumpId"] == n
            assert it["autoContinue"] is True and len(it["params"]) == 7
            assert isinstance(it["command"], int) and it["frame"] in (2, 3)
            if it["frame"] == 3:
                assert it["params"][6] == it["Altitude"]
        assert doc["geoFence"]["version"] == 2 and doc["rallyPoints"]["version"] == 2
        for p in doc["geoFence"]["polygons"]:
            assert set(p) == {"inclusion", "polygon", "version"} and p["version"] == 1
            assert all(len(v) == 2 for v in p["polygon"])
        for c in doc["geoFence"]["circles"]:
            assert set(c) == {"circle", "inclusion", "version"}
            assert set(c["circle"]) == {"center", "radius"}
        assert all(len(pt) == 3 for pt in doc["rallyPoints"]["points"])
        assert _cmds(doc)[-1] == 21


# -- the round trip: items back into positions and times ------------------------------------


def _to_enu(lat, lon, origin):
    lat0 = math.radians(origin[0])
    s2 = math.sin(lat0) ** 2
    n = WGS84_A_M / math.sqrt(1 - WGS84_E2 * s2)
    m = n * (1 - WGS84_E2) / (1 - WGS84_E2 * s2)
    return math.radians(lon - origin[1]) * n * math.cos(lat0), math.radians(lat - origin[0]) * m


def replay(doc, origin, pad):
    """(t, p) after each item, read as the file's timing model says (runtime/qgc.py)."""
    t, p, speed = 0.0, tuple(pad), {}
    out = [(t, p)]
    for it in doc["mission"]["items"]:
        c, prm = it["command"], it["params"]
        if c == 178:
            speed[prm[0]] = prm[1]
        elif c in (93, 19):  # delay on the ground, hold in the air
            t += prm[0]
            out.append((t, p))
        elif c in (16, 21, 22):
            q = (*_to_enu(prm[4], prm[5], origin), prm[6])
            h, v = math.hypot(q[0] - p[0], q[1] - p[1]), q[2] - p[2]
            dt = h / speed[1] if h >= 0.05 else 0.0
            if abs(v) >= 0.05:
                dt = max(dt, abs(v) / speed[2 if v > 0 else 3])
            t, p = t + dt, q
            out.append((t, p))
    return out


def _at(samples, t):
    for (t0, a), (t1, b) in zip(samples, samples[1:], strict=False):
        if t0 <= t <= t1:
            s = 0.0 if t1 == t0 else (t - t0) / (t1 - t0)
            return tuple(a[i] + s * (b[i] - a[i]) for i in range(3))
    return samples[-1][1] if t > samples[-1][0] else samples[0][1]


def _assert_round_trip(plan, docs, origin):
    for uid, doc in docs.items():
        wps = plan.uavs[uid].waypoints
        samples = replay(doc, origin, wps[0].p)
        worst = max(math.dist(_at(samples, w.t_s), w.p) for w in wps)
        assert worst <= MARGIN_M, f"{uid}: {worst:.2f} m off the verified plan"
        landed = max(w.t_s for w in wps if w.p[2] > 0)
        assert samples[-1][0] == pytest.approx(landed, abs=1.0)  # touch-down on time


def test_round_trip_recovers_positions_and_times(exported, plan, sc):
    _, docs = exported
    g = sc.geo_origin
    _assert_round_trip(plan, docs, (g.lat, g.lon, g.alt_m))


def test_round_trip_of_a_compiled_mission():
    """The paper's unified mission, compiled on a generated scene: its relay's 0.1-9.2 m/s
    profile and the searcher's late take-off come back within the margin."""
    from importlib.resources import files

    from knowledge_base.generator import generate_scene
    from verifier import verify

    sc, kb = generate_scene(7), load_kb()
    text = (files("knowledge_base") / "data" / "exemplars" / "unified-sar.crf").read_text()
    v = verify(text, "unified-sar.crf", sc, kb)
    assert v.plan is not None
    view, limits = scene_view(sc), limits_from_kb(kb)
    docs = {u: qgc_plan(t, view, limits) for u, t in v.plan.uavs.items()}
    _assert_round_trip(v.plan, docs, view.geo_origin)
    assert 93 in _cmds(docs["UAV2"])
