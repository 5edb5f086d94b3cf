"""The online monitor on hand-set true states: one violation per episode, with code and UAV."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from knowledge_base.geometry import Circle
from runtime.monitor import Monitor
from runtime.params import Limits
from runtime.scene_view import scene_view
from runtime.sensors import GroundMap
from tests.runtime_plans import scene
from verifier.rules import AltitudeRule, AvoidRule, Rules

ROLES = {"UAV1": "inspector", "UAV2": "searcher", "UAV3": "relay"}
UP = dict.fromkeys(ROLES, True)


@pytest.fixture
def mon():
    view = scene_view(scene())
    return Monitor(view, Limits(), ROLES, GroundMap(view, 2.0, 50.0))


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
    mon = Monitor(view, Limits(), ROLES, GroundMap(view, 2.0, 50.0), rules)
    pos = {"UAV1": (545, 0, 100), "UAV2": (300, 0, 70), "UAV3": (300, 25, 110)}
    mon.tick(1.0, pos, UP, [])
    got = set(codes(mon))
    assert ("CRF-E303", "UAV3") in got and ("CRF-E306", "UAV1") in got
    assert ("CRF-E306", "UAV2") not in got
