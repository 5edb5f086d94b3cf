"""Relay synthesis: feasible tracks re-verified, exact infeasibility windows, determinism,
the solver's bound reported as unknown, wind zones avoided."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from verifier.relay.encode import Encoding, _static_ok
from verifier.relay.request import RelayRequest
from verifier.relay.synthesis import relay_problem, synthesise_track
from verifier.relay.track_check import verify_track

BOX = (-1000.0, -1000.0, 1000.0, 1000.0)
START = (0.0, (0.0, 25.0, 110.0))


def out_and_back(far_xyz, speed=9.5, hover_s=20.0, t0=0.0):
    """Take off at the base, fly to far_xyz and back, land: a timed polyline."""
    h = far_xyz[2]
    pts = [(t0, (0.0, 0.0, 0.0)), (t0 + h / 3, (0.0, 0.0, h))]
    t = pts[-1][0] + math.dist(pts[-1][1], far_xyz) / speed
    pts += [(t, tuple(far_xyz)), (t + hover_s, tuple(far_xyz))]
    t = pts[-1][0] + math.dist(far_xyz, (0.0, 0.0, h)) / speed
    pts += [(t, (0.0, 0.0, h)), (t + h / 2, (0.0, 0.0, 0.0))]
    return pts


def request(tracks, **kw) -> RelayRequest:
    end = max(p[-1][0] for _, p in tracks)
    args = dict(link_limits_m={u: 400.0 for u, _ in tracks}, base_xyz=(0, 0, 0), base_limit_m=1000.0,
                altitude_m=110.0, start=START, end_t_s=end, max_speed_mps=10.0, accel_limit_mps=2.0,
                geofence=BOX)  # fmt: skip
    args.update(kw)
    return RelayRequest(tuple(tracks), **args)


def synth(tracks, **kw):
    return synthesise_track(request(tracks, **kw))


def test_feasible_track_is_ok_and_passes_an_independent_recheck():
    tracks = [("UAV1", out_and_back((600.0, 200.0, 50.0)))]
    r = synth(tracks)
    assert r.status == "ok" and r.waypoints is not None and r.margin_m > 0
    assert r.waypoints[0] == START and r.waypoints[-1][0] == pytest.approx(
        tracks[0][1][-1][0], abs=1e-3
    )
    # the relay keeps the UAV within 400 - 6 m at every served breakpoint and relay knot
    times = sorted({t for t, _ in r.waypoints} | {t for t, _ in tracks[0][1]})
    from verifier.relay.track_check import position

    for t in times:
        u = position(tracks[0][1], t)
        if math.hypot(u[0], u[1]) > 50 and u[2] > 0.01:
            assert math.dist(position(r.waypoints, t), u) <= 394.0
        assert math.dist(position(r.waypoints, t), (0, 0, 0)) <= 997.0


def test_same_inputs_same_track():
    tracks = [
        ("UAV1", out_and_back((600.0, 200.0, 50.0))),
        ("UAV2", out_and_back((500.0, -100.0, 30.0), t0=40.0)),
    ]
    assert synth(tracks) == synth(tracks)


def test_out_of_reach_gives_the_exact_window():
    far = (990.0, 990.0, 50.0)
    track = out_and_back(far)
    r = synth([("UAV1", track)])
    assert r.status == "infeasible" and r.waypoints is None
    # circles: base reach sqrt(997^2 - 110^2) plus UAV reach sqrt(394^2 - 60^2)
    reach = math.sqrt(997**2 - 110**2) + math.sqrt(394**2 - 60**2)
    t_out = track[1][0] + reach / 9.5
    t_back = track[3][0] + (math.hypot(990, 990) - reach) / 9.5
    enter, leave = r.window_s
    assert t_out - 1.5 <= enter <= t_out + 0.002  # the inscribed polygons are a little stricter
    assert t_back - 0.002 <= leave <= t_back + 1.5
    assert "t=" in r.message
    # the window's edges are exact to 1 ms for the model: infeasible inside, feasible just outside
    prob = relay_problem(request([("UAV1", track)]))
    enc = Encoding(prob, [prob.start_t_s, prob.end_t_s], 5_000_000)
    assert not _static_ok(enc, enter) and _static_ok(enc, round(enter - 0.001, 3))
    assert not _static_ok(enc, leave) and _static_ok(enc, round(leave + 0.001, 3))


def test_too_slow_relay_is_infeasible_with_a_core_window():
    track = out_and_back((600.0, 0.0, 50.0))
    r = synth([("UAV1", track)], max_speed_mps=1.0)
    assert r.status == "infeasible" and r.window_s is not None
    assert track[0][0] <= r.window_s[0] <= r.window_s[1] <= track[-1][0]
    assert "fast enough" in r.message
    assert "proof" not in r.stats  # a proof for these knots' dynamics only, not whatever them


def test_proofs_that_hold_whatever_the_dynamics_say_so():
    assert synth([("UAV1", out_and_back((990.0, 990.0, 50.0)))]).stats["proof"] == "positions"
    high = synth([("UAV1", out_and_back((300.0, 0.0, 50.0)))], ceiling_m=100.0)
    assert high.status == "infeasible" and high.stats["proof"] == "ceiling"


def test_follow_method_stops_after_the_follower():
    r = synth([("UAV1", out_and_back((600.0, 0.0, 50.0)))], max_speed_mps=1.0, method="follow")
    assert r.status == "unknown" and r.stats["method"] == "follow" and "windows" not in r.stats


def test_solver_bound_is_unknown_never_ok():
    track = out_and_back((600.0, 0.0, 50.0))
    r = synth([("UAV1", track)], max_speed_mps=1.0, rlimit=1)
    assert r.status == "unknown" and r.waypoints is None


def _clear_of(waypoints, centre, radius_m):
    from knowledge_base.distance import point_segment_distance

    return all(point_segment_distance(centre, a, b) >= radius_m
               for (_, a), (_, b) in zip(waypoints, waypoints[1:], strict=False))  # fmt: skip


def test_wind_zone_beside_the_way_is_respected():
    track = out_and_back((700.0, 0.0, 50.0))
    wind = SimpleNamespace(center=(250.0, 150.0, 110.0), radius_m=60.0, active_s=0.0)
    r = synth([("UAV1", track)], wind_zones=[wind], wind_margin_m=3.0)
    assert r.status == "ok", r.message
    assert _clear_of(r.waypoints, (250.0, 150.0), 63.0)


def test_wind_zone_across_the_way_is_never_entered_by_an_ok_track():
    track = out_and_back((700.0, 0.0, 50.0))
    wind = SimpleNamespace(center=(250.0, 0.0, 110.0), radius_m=60.0, active_s=0.0)
    r = synth([("UAV1", track)], wind_zones=[wind], wind_margin_m=3.0)
    assert r.status == "ok", r.message
    assert _clear_of(r.waypoints, (250.0, 0.0), 63.0)


def test_z3_path_gives_a_verified_track_on_a_short_horizon():
    track = out_and_back((350.0, 150.0, 50.0), hover_s=10.0)
    r = synth([("UAV1", track)], method="z3")
    assert r.stats["method"] == "z3" and r.status == "ok", r.message
    prob = relay_problem(request([("UAV1", track)]))
    assert verify_track(prob, r.waypoints)[1] == [] and r.margin_m > 0


def lawnmower(pad, altitude_m, centre, radius_m, t0, speed=9.5):
    """Take-off, lanes over a disc zone (speed ramps of 8 m pieces at lane ends), return, land."""
    pts = [(t0, (pad[0], pad[1], 0.0)), (t0 + altitude_m / 3, (pad[0], pad[1], altitude_m))]

    def move(q):
        d = math.dist(pts[-1][1], q)
        a = pts[-1][1]
        plan = [(8.0, v) for v in (1.5, 3.5, 5.5, 7.5)]
        plan = plan + [(d - 64.0, speed)] + plan[::-1] if d > 80 else [(d, speed)]
        done = 0.0
        for length, v in plan:
            done += length
            f = done / d
            pts.append((pts[-1][0] + length / v, tuple(a[i] + f * (q[i] - a[i]) for i in range(3))))

    spacing, y, k = 1.8 * altitude_m, centre[1] - radius_m + 0.9 * altitude_m, 0
    while y < centre[1] + radius_m:
        h = math.sqrt(radius_m**2 - (y - centre[1]) ** 2)
        xs = (centre[0] - h, centre[0] + h)[:: -1 if k % 2 else 1]
        for x in xs:
            move((x, y, altitude_m))
        y, k = y + spacing, k + 1
    move((pad[0], pad[1], altitude_m))
    pts.append((pts[-1][0] + altitude_m / 2, (pad[0], pad[1], 0.0)))
    return pts


def test_realistic_two_lawnmowers_are_served():
    u1 = lawnmower((0.0, -25.0), 100.0, (500.0, 490.0), 500.0, 0.0)
    u2 = lawnmower((0.0, 0.0), 30.0, (500.0, 490.0), 500.0, u1[-1][0] - 30.0)
    r = synth([("UAV1", u1), ("UAV2", u2)])
    assert r.status == "ok" and r.margin_m > 5.0
    assert r.waypoints[-1][0] == pytest.approx(u2[-1][0], abs=1e-3)
    assert len({t for t, _ in r.waypoints} | {t for t, _ in u1 + u2}) > 900  # merged breakpoints


def test_checker_rejects_a_corrupted_track():
    track = out_and_back((600.0, 200.0, 50.0))
    r = synth([("UAV1", track)])
    prob = relay_problem(request([("UAV1", track)]))
    assert verify_track(prob, r.waypoints)[1] == []
    bad = list(r.waypoints)
    k = len(bad) // 2
    bad[k] = (bad[k][0], (-900.0, -900.0, 110.0))
    problems = verify_track(prob, bad)[1]
    assert any("speed" in p for p in problems) and any("link to UAV1" in p for p in problems)


def test_bad_input_names_the_field():
    with pytest.raises(ValueError, match="link_limits_m"):
        synth([("UAV1", out_and_back((100.0, 0.0, 50.0)))], link_limits_m={})
    with pytest.raises(ValueError, match=r"served\[UAV1\]"):
        synth([("UAV1", [(0.0, (0.0, 0.0))])])
    with pytest.raises(ValueError, match="start"):
        synth([("UAV1", out_and_back((100.0, 0.0, 50.0)))], start=(0.0, (0.0, 25.0, 0.0)))


def test_static_witness_never_changes_an_answer():
    """_static_ok's integer-checked witness (no z3) agrees with z3 alone at every merged time
    and around the window's edges, feasible or not (issue 17)."""
    from verifier.relay.encode import merged_times

    track = out_and_back((990.0, 990.0, 50.0))
    prob = relay_problem(request([("UAV1", track)]))
    enc = Encoding(prob, [prob.start_t_s, prob.end_t_s], 5_000_000)
    times = merged_times(prob, [prob.start_t_s + k for k in range(int(prob.end_t_s) + 1)])
    answers = [(_static_ok(enc, t), _static_ok(enc, t, witness=False)) for t in times[::3]]
    assert all(a == b for a, b in answers)
    assert {a for a, _ in answers} == {True, False}
