"""The online monitor on hand-set true states: one violation per episode, with code and UAV."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from knowledge_base.geometry import Circle
from runtime.monitor import Monitor
from runtime.params import limits_from_kb
from runtime.scene_view import scene_view
from runtime.sensors import GroundMap
from tests.support.runtime_plans import scene
from verifier.resolution.rules import AltitudeRule, AvoidRule, Rules

ROLES = {"UAV1": "inspector", "UAV2": "searcher", "UAV3": "relay"}
UP = dict.fromkeys(ROLES, True)


@pytest.fixture
def mon():
    view = scene_view(scene())
    return Monitor(view, limits_from_kb(None), ROLES, GroundMap(view, 2.0, 50.0))


def codes(m):
    return [(v.code, v.uav) for v in m.violations]


def test_separation_only_between_airborne_uavs(mon):
    pos = {"UAV1": (10, 0, 80), "UAV2": (10.8, 0, 80), "UAV3": (0, 25, 80)}
    mon.tick(1.0, pos, {**UP, "UAV2": False}, [])
    assert ("CRF-E302", "UAV1") not in codes(mon)
    mon.tick(2.0, pos, UP, [])
    assert codes(mon) == [("CRF-E302", "UAV1")] and "0.80 m" in mon.violations[0].message


def test_episode_opens_once_and_closes(mon):
    far = {"UAV1": (0, -25, 100), "UAV2": (600, 0, 70), "UAV3": (0, 25, 110)}
    near = {**far, "UAV2": (300, 0, 70)}
    for t in (1.0, 2.0, 3.0):
        mon.tick(t, far, UP, [])
    mon.tick(4.0, near, UP, [])
    (v,) = mon.violations
    assert (v.code, v.uav, v.t_s, v.end_s) == ("CRF-E401", "UAV2", 1.0, 4.0)
    assert mon.link_ok["UAV2"] is True


def test_ceiling_fence_unmapped_and_wind(mon):
    pos = {"UAV1": (0, -25, 125), "UAV2": (1005, 0, 20), "UAV3": (700, 0, 40)}
    wind = SimpleNamespace(zone_id="w1", center=(700, 0, 40), radius_m=30)
    mon.tick(1.0, pos, UP, [wind])
    got = set(codes(mon))
    assert {
        ("CRF-E303", "UAV1"),
        ("CRF-E305", "UAV2"),
        ("CRF-E304", "UAV2"),
        ("CRF-E307", "UAV3"),
        ("CRF-E304", "UAV3"),
    } <= got


def test_mapped_ground_allows_low_flight(mon):
    mon.ground.raster.mark_capsule((700, 0), (720, 0), 50.0, 0.5, whole_cell=True)
    pos = {"UAV1": (0, -25, 0), "UAV2": (710, 0, 20), "UAV3": (0, 25, 0)}
    mon.tick(1.0, pos, {"UAV1": False, "UAV2": True, "UAV3": False}, [])
    assert ("CRF-E304", "UAV2") not in codes(mon)
    mon.tick(2.0, {**pos, "UAV2": (790, 0, 20)}, {"UAV1": False, "UAV2": True, "UAV3": False}, [])
    assert ("CRF-E304", "UAV2") in codes(mon)


def test_program_rules_altitude_and_avoid():
    view = scene_view(scene())
    rules = Rules(
        altitudes=(AltitudeRule("UAV3", "<=", 100.0),),
        avoids=(AvoidRule(Circle((500.0, 0.0), 40.0), 10.0, "sector B"),),
    )
    mon = Monitor(view, limits_from_kb(None), ROLES, GroundMap(view, 2.0, 50.0), rules)
    pos = {"UAV1": (545, 0, 100), "UAV2": (300, 0, 70), "UAV3": (300, 25, 110)}
    mon.tick(1.0, pos, UP, [])
    got = set(codes(mon))
    assert ("CRF-E303", "UAV3") in got and ("CRF-E306", "UAV1") in got
    assert ("CRF-E306", "UAV2") not in got


# A 20 m cylinder known before flight, and a 30 m box only mapping can reveal.
TANK = {"id": "tank", "kind": "cylinder", "center": [600, 0], "radius_m": 5, "height_m": 20,
        "known": True}  # fmt: skip
HIDDEN = {"id": "hut", "kind": "box", "center": [800, 0], "size_m": [10, 10], "height_m": 30}


def _obstacle_monitor(rules=None):
    view = scene_view(scene(obstacles=[TANK, HIDDEN]))
    return Monitor(view, limits_from_kb(None), ROLES, GroundMap(view, 2.0, 50.0), rules)


def _clearance(m, uav="UAV2"):
    return [v for v in m.violations if v.code == "CRF-E301" and v.uav == uav]


def test_clearance_to_a_known_obstacle_without_contact():
    """Skimming a known obstacle breaks rule 1 though nothing touches: 3 m from the tank's
    side (limit 5 m + 0.5 m airframe), then 4 m above its top, then clear and above."""
    m = _obstacle_monitor()
    base = {"UAV1": (0, -25, 0), "UAV3": (0, 25, 0)}
    down = {"UAV1": False, "UAV2": True, "UAV3": False}
    m.tick(1.0, {**base, "UAV2": (608, 0, 10)}, down, [])
    (v,) = _clearance(m)
    assert v.t_s == 1.0 and "tank" in v.message and v.worst == pytest.approx(3.0)
    m.tick(2.0, {**base, "UAV2": (600, 0, 24)}, down, [])
    assert len(_clearance(m)) == 1 and _clearance(m)[0].end_s is None  # one episode
    m.tick(3.0, {**base, "UAV2": (600, 0, 26)}, down, [])
    assert _clearance(m)[0].end_s == 3.0  # 6 m above the top: clear


def test_clearance_uses_the_programs_clearance():
    m = _obstacle_monitor(Rules(clearance_m=10.0))
    pos = {"UAV1": (0, -25, 0), "UAV2": (613, 0, 10), "UAV3": (0, 25, 0)}
    m.tick(1.0, pos, {"UAV1": False, "UAV2": True, "UAV3": False}, [])
    (v,) = _clearance(m)
    assert "clearance 10 m" in v.message  # 8 m from the side: fine by the KB's 5 m, not by 10 m


def test_clearance_to_a_hidden_obstacle_once_mapping_has_seen_it():
    m = _obstacle_monitor()
    pos = {"UAV1": (0, -25, 0), "UAV2": (808, 0, 20), "UAV3": (0, 25, 0)}
    up = {"UAV1": False, "UAV2": True, "UAV3": False}
    m.tick(1.0, pos, up, [])
    assert _clearance(m) == []  # not known yet: only a contact would tell
    m.ground.discovered["hut"] = 1.5
    m.tick(2.0, pos, up, [])
    (v,) = _clearance(m)
    assert v.t_s == 2.0 and "hut" in v.message


def test_no_clearance_violation_on_the_ground():
    m = _obstacle_monitor()
    pos = {"UAV1": (0, -25, 0), "UAV2": (606, 0, 0), "UAV3": (0, 25, 0)}
    m.tick(1.0, pos, {"UAV1": False, "UAV2": False, "UAV3": False}, [])
    assert _clearance(m) == []
