"""Issue 17: the clearance check's broad phase (every obstacle at once: boxes, a supporting-plane
lower bound of the distance, the separating-axis test) leaves exactly the segments that the
exact distance of every segment to every obstacle flags, with the same floats; on random
tracks weaving round turned boxes and cylinders, and on the benchmark plans."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from crf_compiler.bench.synthetic import bench_rules, bench_scene, three_uav_plan
from knowledge_base.scene import BoxObstacle, CylinderObstacle
from verifier.checks import clearance
from verifier.checks.context import Context, PlanArrays, TrackArrays
from verifier.geometry.exact import (
    _aabb_floats,
    segments_near_solids,
    segments_solid_distance,
    solid_aabb,
    solid_floats,
    solid_params,
    solid_point_distance,
    sublevel_intervals,
)
from verifier.plan import Plan, UavTrack, Waypoint
from verifier.resolution.rules import Rules

SETTINGS = settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.too_slow])
RULES = Rules()
LIMIT = clearance.clearance_limit_m(RULES)


class _Scene:
    def __init__(self, obstacles) -> None:
        self.obstacles = tuple(obstacles)

    def known_obstacles(self):
        return self.obstacles


near = st.floats(-45.0, 45.0, allow_nan=False).map(lambda v: round(v, 2))
low = st.one_of(st.just(0.0), st.floats(0.0, 60.0).map(lambda v: round(v, 2)))


@st.composite
def obstacles(draw) -> list:
    out = []
    for i in range(draw(st.integers(1, 4))):
        c = (draw(near), draw(near))
        if draw(st.booleans()):
            size = (draw(st.floats(0.5, 40.0)), draw(st.floats(0.5, 40.0)))
            yaw = draw(st.floats(-180.0, 180.0))
            out.append(BoxObstacle(f"ob{i}", c, size, draw(st.floats(1.0, 50.0)), yaw, None, True))
        else:
            r = draw(st.floats(0.5, 20.0))
            out.append(CylinderObstacle(f"ob{i}", c, r, draw(st.floats(1.0, 50.0)), None, True))
    return out


@st.composite
def weaving(draw, uav: str) -> UavTrack:
    """Short and long segments near the obstacles, some on the ground, some repeated points."""
    t, wps = draw(st.floats(0.0, 10.0)), []
    for _ in range(draw(st.integers(2, 14))):
        p = (draw(near), draw(near), draw(low))
        if wps and draw(st.integers(0, 5)) == 0:
            p = wps[-1].p
        wps.append(Waypoint(t, p))
        t += draw(st.floats(0.5, 30.0))
    return UavTrack(uav, "searcher", tuple(wps))


@st.composite
def cases(draw):
    n = draw(st.integers(1, 3))
    plan = Plan("random", "none", {f"UAV{i}": draw(weaving(f"UAV{i}")) for i in range(1, n + 1)})
    return plan, _Scene(draw(obstacles()))


def _plain(arrays: PlanArrays, obs, limit: float) -> list:
    """Every segment against every obstacle with segments_solid_distance; the windows below
    the limit by bisection on solid_point_distance."""
    out = []
    k = np.flatnonzero(arrays.real)
    for ob in obs:
        solid = ob.solid()
        d, s = segments_solid_distance(arrays.p[k], arrays.p[k + 1], solid)
        bad = np.flatnonzero(d < limit)
        if len(bad) == 0:
            continue
        a, b = arrays.p[k[bad]], arrays.p[k[bad] + 1]
        win = sublevel_intervals(
            lambda u, a=a, b=b, solid=solid: solid_point_distance(a + u[:, None] * (b - a), solid),
            s[bad],
            limit,
        )
        out.append((ob.id, k[bad], d[bad], s[bad], win))
    return out


def _fast(arrays: PlanArrays, obs, limit: float) -> list:
    return [(ob.id, *rest) for ob, *rest in clearance._near_segments(arrays, obs, limit)]


def _same(got: list, want: list) -> bool:
    flat = lambda xs: [  # noqa: E731
        (i, *(np.asarray(a).tolist() for a in (k, d, s, *w))) for i, k, d, s, w in xs
    ]
    return flat(got) == flat(want)


@SETTINGS
@given(case=cases(), limit=st.sampled_from([LIMIT, 0.5, 20.0]))
def test_broad_phase_leaves_the_segments_the_exact_distance_flags(case, limit):
    plan, scene = case
    arrays = Context.build(plan, RULES, scene).plan_arrays
    assert _same(_fast(arrays, scene.obstacles, limit), _plain(arrays, scene.obstacles, limit))


@SETTINGS
@given(case=cases(), limit=st.floats(0.1, 30.0))
def test_broad_phase_keeps_every_segment_below_the_limit(case, limit):
    """segments_near_solids is a superset: no segment with a distance below the limit is lost."""
    plan, scene = case
    arrays = Context.build(plan, RULES, scene).plan_arrays
    lo, hi = arrays.segment_bounds
    solids = [ob.solid() for ob in scene.obstacles]
    which, ks = segments_near_solids(arrays.p, lo, hi, solids, limit, 1e-6)
    kept = set(zip(which.tolist(), ks.tolist(), strict=True))
    k = np.flatnonzero(arrays.real)
    for i, solid in enumerate(solids):
        d, _ = segments_solid_distance(arrays.p[k], arrays.p[k + 1], solid)
        assert {(i, kk) for kk in k[d < limit].tolist()} <= kept


def test_a_pass_round_a_wall_end_is_bounded_without_the_exact_distance():
    """Short segments round the end of a turned wall, 1 m outside the limit: the supporting
    planes rule them all out; 1 m inside it they are all kept and flagged."""
    wall = BoxObstacle("wall", (0.0, 0.0), (50.0, 3.0), 30.0, 30.0, None, True)
    solids = [wall.solid()]
    for gap, flagged in ((1.0, False), (-1.0, True)):
        r = 1.5 + LIMIT + gap  # round the wall's end, centred on it, at z = 10 m
        end = np.array([25.0 * np.cos(np.pi / 6), 25.0 * np.sin(np.pi / 6)])
        ang = np.linspace(-1.2, 1.2, 25) + np.pi / 6
        wps = tuple(
            Waypoint(float(i), (end[0] + r * np.cos(a), end[1] + r * np.sin(a), 10.0))
            for i, a in enumerate(ang)
        )
        plan = Plan("wall", "none", {"UAV1": UavTrack("UAV1", "searcher", wps)})
        arrays = Context.build(plan, RULES, _Scene([wall])).plan_arrays
        lo, hi = arrays.segment_bounds
        which, _ = segments_near_solids(arrays.p, lo, hi, solids, LIMIT, 1e-6)
        assert (len(which) > 0) == flagged
        assert _same(_fast(arrays, [wall], LIMIT), _plain(arrays, [wall], LIMIT))


def test_the_benchmark_plan_gives_the_plain_hits():
    plan, scene = three_uav_plan(), bench_scene(3)
    arrays = Context.build(plan, bench_rules(3), scene).plan_arrays
    obs = scene.known_obstacles()
    for limit in (LIMIT, 40.0, 120.0):
        assert _same(_fast(arrays, obs, limit), _plain(arrays, obs, limit))


@SETTINGS
@given(case=cases())
def test_plan_arrays_are_each_tracks_plain_arrays(case):
    plan, scene = case
    ctx = Context.build(plan, RULES, scene)
    arrays = ctx.plan_arrays
    for u, a in ctx.tracks.items():
        plain = TrackArrays.of(plan.uavs[u])
        assert np.array_equal(a.t, plain.t) and np.array_equal(a.p, plain.p)
    for k in range(len(arrays.t) - 1):
        u = arrays.names[arrays.owner[k]]
        first = arrays.starts[arrays.owner[k]]
        assert arrays.real[k] == (k + 1 - first < len(plan.uavs[u].waypoints))


@SETTINGS
@given(obs=obstacles(), grow=st.floats(0.0, 50.0))
def test_solid_tables_from_floats_are_solid_params_and_solid_aabb(obs, grow):
    for ob in obs:
        kind, center, yaw, half = solid_params(ob.solid())
        fk, fc, fy, fh = solid_floats(ob.solid())
        assert (fk, fy) == (kind, yaw) and np.array(fc).tobytes() == center.tobytes()
        assert np.array(fh).tobytes() == half.tobytes()
        lo, hi = solid_aabb(ob.solid(), grow)
        flo, fhi = _aabb_floats(fk, fc, fy, fh, grow)
        assert np.array(flo).tobytes() == lo.tobytes() and np.array(fhi).tobytes() == hi.tobytes()
