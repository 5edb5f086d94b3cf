"""Issue 18: failsafe routes kept clear of the other UAVs and of unmapped ground.

Nine-UAV benchmark, seed 20: escort UAV3 (80 m) hovered right over UAV1 returning at 90 m, and
UAV1 came down to its pad through it (CRF-E302). Seed 10: UAV4, sent home by a wind alert, was
to map UAV2's next strips; UAV2 stayed on its plan and scanned them at 30 m (CRF-E304)."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from runtime.failsafe import EscortReference, _low_ahead

BASE = (0.0, 0.0, 0.0)
BASE_R = 60.0


def _lim():
    return SimpleNamespace(
        collision_distance_m=1.0, airframe_radius_m=0.25, tracking_margin_m=6.0,
        cruise_speed_mps=9.5, accel_mps2=2.0, relay_base_m=1000.0,
        safe_transit_altitude_m=60.0,
    )  # fmt: skip


class _Ground:
    """Mapped where x < mapped_to_x (and in the base area)."""

    def __init__(self, mapped_to_x: float) -> None:
        self.mapped_to_x = mapped_to_x

    def is_mapped(self, x: float, y: float, t_s: float) -> bool:
        return math.hypot(x, y) <= BASE_R or x < self.mapped_to_x


def _sim(states: dict, modes: dict, ground=None):
    """A stand-in for runtime.flight._Sim with what the failsafe reads."""
    monitor = SimpleNamespace(
        outside_base=lambda p: math.hypot(p[0], p[1]) > BASE_R,
        rules=SimpleNamespace(wind=None),
    )
    uavs = {u: SimpleNamespace(mode=m, airborne=states[u][2] > 0.5) for u, m in modes.items()}
    view = SimpleNamespace(base=BASE, wind_zones=[])
    return SimpleNamespace(
        lim=_lim(), monitor=monitor, view=view, alerted=[], uavs=uavs, ground=ground,
        last_state={u: (p, None, (0.0, 0.0, 0.0), None) for u, p in states.items()},
    )  # fmt: skip


def _escort(states, modes, served):
    sim = _sim(states, modes)
    return sim, EscortReference(sim, "UAV3", served)


def test_the_escort_does_not_sit_over_the_uav_it_serves():
    """One served UAV out, 20 m from its escort: the goal stays a standoff off it (before: the
    UAV's own x, y, where its landing descent later went through the escort)."""
    states = {"UAV1": (300.0, 0.0, 90.0), "UAV3": (280.0, 0.0, 80.0)}
    sim, esc = _escort(states, {"UAV1": "return", "UAV3": "escort"}, ["UAV1"])
    g = esc.goal()
    assert math.hypot(g[0] - 300.0, g[1]) >= esc.standoff_m() - 1e-9
    assert g[0] < 300.0 and abs(g[1]) < 1e-9  # on the escort's side
    assert esc.standoff_m() == pytest.approx(1.0 + 12.0 + 9.5)


def test_with_every_served_uav_in_the_base_area_the_escort_holds_clear_of_them():
    """UAV1 descends to its pad inside the base area right under the escort: the escort holds
    where it is, pushed off UAV1 (before: over UAV1, the mean of the served UAVs)."""
    states = {"UAV1": (0.0, -25.0, 85.0), "UAV3": (0.0, -20.0, 80.0), "UAV2": (5.0, 5.0, 40.0)}
    sim, esc = _escort(states, {"UAV1": "return", "UAV3": "escort", "UAV2": "return"}, ["UAV1"])
    g = esc.goal()
    for u in ("UAV1", "UAV2"):
        p = states[u]
        assert math.hypot(g[0] - p[0], g[1] - p[1]) >= esc.standoff_m() - 1e-6, u
    far = {"UAV1": (0.0, -25.0, 85.0), "UAV3": (100.0, 40.0, 80.0)}
    _, esc2 = _escort(far, {"UAV1": "return", "UAV3": "escort"}, ["UAV1"])
    assert esc2.goal() == pytest.approx((100.0, 40.0))  # clear already: it stays


class _Low:
    """A plan reference flying +x at 9.5 m/s and 30 m from x=100 at t=0."""

    end_s = 100.0

    def at(self, t_s: float):
        return (100.0 + 9.5 * t_s, 0.0, 30.0), (9.5, 0.0, 0.0), (0.0, 0.0, 0.0)


def test_a_uav_on_its_plan_stops_before_ground_left_unmapped():
    """Ground mapped to x=150: at 30 m, 9.5 m/s from x=100 it would be over unmapped ground in
    5.3 s. With UAV4 off its plan that is foreseen; with every UAV on its plan it is not
    (the verified plan's mapping comes as planned)."""
    states = {"UAV2": (100.0, 0.0, 30.0), "UAV4": (500.0, 0.0, 90.0)}
    U = SimpleNamespace(ref=_Low(), mode="plan", airborne=True)
    sent = _sim(states, {"UAV2": "plan", "UAV4": "return"}, _Ground(150.0))
    assert _low_ahead(sent, "UAV2", U, 0.0)
    planned = _sim(states, {"UAV2": "plan", "UAV4": "plan"}, _Ground(150.0))
    assert not _low_ahead(planned, "UAV2", U, 0.0)
    mapped = _sim(states, {"UAV2": "plan", "UAV4": "return"}, _Ground(1e9))
    assert not _low_ahead(mapped, "UAV2", U, 0.0)
    farther = _sim(states, {"UAV2": "plan", "UAV4": "return"}, _Ground(400.0))
    assert not _low_ahead(farther, "UAV2", U, 0.0)  # beyond the look-ahead: not yet


@pytest.mark.slow
@pytest.mark.parametrize("seed", [10, 20])
def test_nine_uav_bench_scenes_fly_without_violations(seed):
    """`crf bench mission --fleet nine --seed 10|20 --configs full`: seed 20 (UAV1 landed
    through its escort, CRF-E302) and seed 10 (UAV2 low over ground UAV4 never mapped,
    CRF-E304) fly with no violation."""
    from crf_compiler.bench.mission import SceneJob, run_scene
    from crf_compiler.planning.factory import BackendOptions

    (run,) = run_scene(SceneJob(0, seed, ("full",), BackendOptions(), fleet="nine"))
    assert run["flown"] and run["violation_codes"] == [], run
    assert run["decisions"].get("failsafe_return", 0) >= 1  # the failsafes did act
