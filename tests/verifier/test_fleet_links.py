"""Issue 18: rule 3 with several relays (met by any airborne relay within 400 m), checked on a
six-UAV fleet: two-team missions and their metamorphic variants, each verdict agreed by the
independent referee; the exact windows on hand-built tracks; the relay synthesis, the timing
allowance and the in-flight monitor reading the rule."""

from __future__ import annotations

import dataclasses
import inspect
import shutil

import numpy as np
import pytest

from knowledge_base.generator import generate_scene
from knowledge_base.kb import builtin_kb_dir, load_kb
from knowledge_base.scene import UavStart
from runtime import simulate
from runtime.gate import Verification
from tests.verifier.referee import referee
from verifier import verify
from verifier.checks import links
from verifier.checks.context import Context
from verifier.checks.timing import kept_for_detours
from verifier.plan import Plan, UavTrack, Waypoint
from verifier.resolution.rules import ANY_RELAY, LinkRule, Rules

SIX_PADS = {"UAV4": (-20.0, -25.0), "UAV5": (-20.0, 0.0), "UAV6": (-20.0, 25.0)}
TEAM1 = "relay UAV1, UAV2 altitude 100 m"
TEAM2 = "relay UAV4, UAV5 altitude 110 m"  # 10 m above team 1's relay: never 7 m apart
WEST5 = "goto (100, 300) altitude 70 m"  # in team 1's half, near its relay's track


@pytest.fixture(scope="module")
def kb6(tmp_path_factory):
    """The `six` fleet: the shipped one when load_kb takes a fleet, else the built-in KB with
    UAV4-6 (copies of UAV1-3's entries) added to its fleet.yaml in a temporary copy."""
    if "fleet" in inspect.signature(load_kb).parameters:
        return load_kb(fleet="six")
    root = tmp_path_factory.mktemp("kb6") / "kb"
    shutil.copytree(builtin_kb_dir(), root)
    text = (root / "fleet.yaml").read_text()
    blocks = {
        u: text.split(f"{u}:\n")[1].split("\nUAV")[0].rstrip() for u in ("UAV1", "UAV2", "UAV3")
    }
    extra = "".join(
        f"{new}:\n{blocks[old]}\n"
        for new, old in (("UAV4", "UAV1"), ("UAV5", "UAV2"), ("UAV6", "UAV3"))
    )
    (root / "fleet.yaml").write_text(text.rstrip() + "\n" + extra)
    return load_kb(root)


@pytest.fixture(scope="module")
def scene6():
    """Scene 3 (zone centre (356, 491), no wind) with pads for UAV4-6."""
    scene = generate_scene(3)
    paper = tuple(u for u in scene.uavs if u.id in ("UAV1", "UAV2", "UAV3"))
    more = tuple(UavStart(u, (x, y, 0.0)) for u, (x, y) in SIX_PADS.items())
    return dataclasses.replace(scene, uavs=paper + more)


def _task(name: str, uav: str, *actions: str) -> str:
    return f"\ntask {name} by {uav} {{\n" + "".join(f"  {a}\n" for a in actions) + "}\n"


def mission(constraints=(), relay1=TEAM1, relay2=TEAM2, uav5=("goto (650, 600) altitude 70 m",),
            map2="rect (450, 450) (600, 600)", fly3=True, fly4=True, fly6=True) -> str:  # fmt: skip
    """Team 1 (UAV1-3) in the zone's west half, team 2 (UAV4-6) in its east half."""
    text = 'mission "two-teams"\n\nfleet {\n'
    text += "".join(
        f"  UAV{i} as {r}\n" for i, r in enumerate(["inspector", "searcher", "relay"] * 2, 1)
    )
    text += "}\n"
    if constraints:
        text += "\nconstraints {\n" + "".join(f"  {c}\n" for c in constraints) + "}\n"
    scan = "scan {} with scene pattern lawnmower altitude {}"
    text += _task(
        "map1", "UAV1", "takeoff 80 m", scan.format("rect (100, 450) (250, 600)", "80 m"), "return"
    )
    text += _task(
        "search1", "UAV2", "takeoff 70 m", "goto (150, 350) altitude 70 m", "hold 60 s", "return"
    )
    if fly3:
        text += _task("relay1", "UAV3", "takeoff 100 m", relay1, "return")
    if fly4:
        text += _task("map2", "UAV4", "takeoff 90 m", scan.format(map2, "90 m"), "return")
    text += _task("search2", "UAV5", "takeoff 70 m", *uav5, "hold 60 s", "return")
    if fly6:
        text += _task("relay2", "UAV6", "takeoff 110 m", relay2, "return")
    return text


def _check(text: str, scene, kb):
    """Verify; the referee must agree: nothing on a valid plan; on one whose only errors are
    E401, link findings (rule 3 or a stated link) for exactly the UAVs the E401s name."""
    v = verify(text, "two.crf", scene, kb)
    assert v.plan is not None, [d.message for d in v.diagnostics]
    found = referee(v.program, v.plan, scene, kb)
    if v.verdict == "valid":
        assert found == [], [str(f) for f in found]
    elif set(_errors(v)) == {"CRF-E401"}:
        rules = [f.rule for f in found]
        assert all(r.startswith(("kb: rule 3 for ", "link ")) for r in rules), rules
        by_referee = {r.split()[-1] if r.startswith("kb") else r.split()[1] for r in rules}
        assert by_referee == {_blamed(d) for d in _e401(v)}
    return v


def _blamed(d) -> str:
    """The UAV an E401 is about: `link UAV5 -- ...` or `UAV5 is out ...`."""
    words = d.message.split()
    return words[1] if words[0] == "link" else words[0]


def _e401(v) -> list:
    return [d for d in v.diagnostics if d.code == "CRF-E401"]


def _at(plan: Plan, uav: str, t: float) -> np.ndarray:
    """Where `uav` is planned at t (linear between waypoints), from the waypoints alone."""
    w = plan.uavs[uav].waypoints
    ts = [x.t_s for x in w]
    return np.array([np.interp(t, ts, [x.p[i] for x in w]) for i in range(3)])


def _errors(v) -> list[str]:
    return [d.code for d in v.diagnostics if d.is_error]


def test_two_teams_are_valid_and_rule_3_is_one_rule_per_field_uav(kb6, scene6):
    v = _check(mission(), scene6, kb6)
    assert v.verdict == "valid", [d.message for d in v.diagnostics]
    rules = {(r.a, r.b): r for r in v.rules.links}
    assert sorted(rules) == [("UAV1", ANY_RELAY), ("UAV2", ANY_RELAY), ("UAV3", "base"),
                             ("UAV4", ANY_RELAY), ("UAV5", ANY_RELAY), ("UAV6", "base")]  # fmt: skip
    assert rules[("UAV5", ANY_RELAY)].any_of == ("UAV3", "UAV6")
    assert rules[("UAV5", ANY_RELAY)].max_m == 400.0 and rules[("UAV6", "base")].max_m == 1000.0
    assert set(v.rules.relay_serves) == {("UAV3", "UAV1"), ("UAV3", "UAV2"), ("UAV6", "UAV4"),
                                         ("UAV6", "UAV5")}  # fmt: skip


def test_uav5_out_of_range_of_both_relays_is_one_e401_with_its_window(kb6, scene6):
    far = mission(relay2="relay UAV4 altitude 110 m", uav5=("goto (700, 150) altitude 70 m",),
                  map2="rect (400, 700) (550, 850)")  # fmt: skip
    v = _check(far, scene6, kb6)
    assert _errors(v) == ["CRF-E401"]
    (d,) = _e401(v)
    cex = d.counterexample
    assert d.message.startswith("link UAV5 -- any relay (UAV3, UAV6): the nearest airborne relay")
    assert cex.limit == 394.0 and cex.value > 600.0 and cex.extra["nearest_relay"] == "UAV3"
    assert list(cex.positions) == ["UAV5", "UAV3", "UAV6"]  # either relay could have met it
    t, p = cex.t_s, cex.positions
    assert np.linalg.norm(np.subtract(p["UAV5"], p["UAV3"])) == pytest.approx(cex.value)
    assert np.allclose(p["UAV5"], _at(v.plan, "UAV5", t), atol=1e-6)
    lo, hi = cex.window_s
    assert lo < t < hi
    # the window is exact: at its ends the nearest airborne relay is at the limit, just
    # inside it farther
    for t, inside in ((lo, lo + 0.5), (hi, hi - 0.5)):
        assert abs(_nearest(v.plan, "UAV5", t) - 394.0) < 0.01
        assert _nearest(v.plan, "UAV5", inside) > 394.0


def _nearest(plan: Plan, uav: str, t: float) -> float:
    """The distance from `uav` to the nearest airborne relay at t."""
    p = _at(plan, uav, t)
    relays = [_at(plan, r, t) for r in ("UAV3", "UAV6")]
    return min(float(np.linalg.norm(p - q)) for q in relays if q[2] > 1e-6)


def test_in_range_of_the_other_teams_relay_only_is_valid(kb6, scene6):
    """UAV5 works in team 1's half: UAV3 keeps it in range, UAV6 (with UAV4, east) does not."""
    text = mission(relay1="relay UAV1, UAV2, UAV5 altitude 100 m",
                   relay2="relay UAV4 altitude 110 m", uav5=(WEST5,))  # fmt: skip
    v = _check(text, scene6, kb6)
    assert v.verdict == "valid", [d.message for d in v.diagnostics]
    times = [w.t_s for w in v.plan.uavs["UAV5"].waypoints if w.p[2] > 1e-6]
    gap = [np.linalg.norm(_at(v.plan, "UAV5", t) - _at(v.plan, "UAV6", t)) for t in times]
    assert max(gap) > 394.0  # really out of UAV6's range for a while


def test_a_relay_on_the_ground_while_the_other_is_in_range_is_valid(kb6, scene6):
    text = mission(
        relay1="relay UAV1, UAV2, UAV5 altitude 100 m", uav5=(WEST5,), fly4=False, fly6=False
    )
    v = _check(text, scene6, kb6)
    assert v.verdict == "valid", [d.message for d in v.diagnostics]


def test_a_relay_on_the_ground_nearby_does_not_serve(kb6, scene6):
    """UAV6 rests on its pad within 400 m of UAV2's work; UAV3 is stationed far away: E401,
    the nearest airborne relay being UAV3 (a dense referee taking the pad as a relay passes it)."""
    text = mission(relay1="station (-300, -300) altitude 100 m until search1.done", uav5=(WEST5,),
                   fly4=False, fly6=False)  # fmt: skip
    v = _check(text, scene6, kb6)
    by_uav = {_blamed(d): d for d in _e401(v)}
    assert sorted(by_uav) == ["UAV1", "UAV2", "UAV5"]
    assert all(d.counterexample.extra["nearest_relay"] == "UAV3" for d in by_uav.values())


def test_both_relays_far_is_e401(kb6, scene6):
    text = mission(relay1="station (-200, -200) altitude 100 m until search2.done",
                   relay2="station (-200, 200) altitude 110 m until search2.done")  # fmt: skip
    v = _check(text, scene6, kb6)
    assert v.verdict == "invalid" and set(_errors(v)) == {"CRF-E401"}
    assert {_blamed(d) for d in _e401(v)} >= {"UAV4", "UAV5"}


def test_no_relay_airborne_is_the_grounded_finding(kb6, scene6):
    v = _check(mission(uav5=(WEST5,), fly3=False, fly6=False), scene6, kb6)
    msgs = sorted(d.message for d in _e401(v))
    assert len(msgs) == 4 and all("while no relay it may depend on (UAV3, UAV6;" in m for m in msgs)
    assert all(d.counterexample.extra == {"grounded": "UAV3, UAV6"} for d in _e401(v))


def test_a_stated_pairwise_link_binds_pairwise(kb6, scene6):
    """`link UAV5 -- UAV6` holds even though UAV3 keeps UAV5 in range; it implies the KB's
    any-relay rule for UAV5, which is dropped (as a tightened rule is)."""
    text = mission(("link UAV5 -- UAV6 <= 400 m",), relay1="relay UAV1, UAV2, UAV5 altitude 100 m",
                   relay2="relay UAV4 altitude 110 m", uav5=(WEST5,))  # fmt: skip
    v = _check(text, scene6, kb6)
    (d,) = _e401(v)
    line = next(i for i, x in enumerate(text.splitlines(), 1) if "link UAV5 -- UAV6" in x)
    assert d.message.startswith("link UAV5 -- UAV6 is ") and d.span.line == line
    assert ("UAV5", ANY_RELAY) not in {(r.a, r.b) for r in v.rules.links}
    assert not any(x.code == "CRF-W603" for x in v.diagnostics)


def test_a_chained_relay_link_is_checked_between_the_two_relays(kb6, scene6):
    """`link UAV6 -- UAV3` chains team 2's relay to team 1's: a pairwise rule between two
    airborne relays, broken where the relays, each following its team, are 619 m apart, and
    met with a limit above that."""
    text = mission(("link UAV6 -- UAV3 <= 400 m",))
    v = _check(text, scene6, kb6)
    (d,) = _e401(v)
    assert d.message.startswith("link UAV6 -- UAV3 is 619.2 m at t = 164.3 s")
    line = next(i for i, x in enumerate(text.splitlines(), 1) if "link UAV6 -- UAV3" in x)
    assert d.span.line == line
    assert _check(mission(("link UAV6 -- UAV3 <= 800 m",)), scene6, kb6).verdict == "valid"


def test_a_looser_pairwise_link_warns_and_both_rules_hold(kb6, scene6):
    v = verify(mission(("link UAV5 -- UAV6 <= 500 m",)), "two.crf", None, kb6)
    (w,) = [d for d in v.diagnostics if d.code == "CRF-W603"]
    assert w.message == (
        "link UAV5 -- UAV6 <= 500 m is looser than the knowledge base's (link UAV5 -- any "
        "relay (UAV3, UAV6) <= 400 m); the knowledge base's rule holds too"
    )
    kept = {(r.a, r.b): r.max_m for r in v.rules.links}
    assert kept[("UAV5", "UAV6")] == 500.0 and kept[("UAV5", ANY_RELAY)] == 400.0


def _farthest(plan: Plan, uav: str, relay: str) -> float:
    """The largest distance from `uav` to `relay` at uav's waypoints outside the base area."""
    out = [w.t_s for w in plan.uavs[uav].waypoints if w.p[2] > 1e-6 and np.hypot(*w.p[:2]) > 47]
    return max(float(np.linalg.norm(_at(plan, uav, t) - _at(plan, relay, t))) for t in out)


def test_a_stated_tighter_link_is_what_the_relay_track_keeps(kb6, scene6):
    """With two relays, UAV6's track keeps UAV5's stated 240 m link (234 m planned), tighter
    than the 254 m it comes to without it; too tight to keep (200 m) is the relay's E402 alone:
    the any-relay findings of UAV4 that UAV6's missing track might have met are not findings."""
    assert _farthest(_check(mission(), scene6, kb6).plan, "UAV5", "UAV6") > 234.0
    v = _check(mission(("link UAV5 -- UAV6 <= 240 m",)), scene6, kb6)
    assert v.verdict == "valid", [d.message for d in v.diagnostics]
    assert _farthest(v.plan, "UAV5", "UAV6") <= 234.0
    v = verify(mission(("link UAV5 -- UAV6 <= 200 m",)), "two.crf", scene6, kb6)
    assert _errors(v) == ["CRF-E402"]


def test_one_relay_keeps_the_pairwise_rule(kb):
    text = (builtin_kb_dir() / "exemplars" / "unified-sar.crf").read_text()
    v = verify(text, "u.crf", None, kb)
    assert all(r.b != ANY_RELAY and r.any_of == () for r in v.rules.links)
    assert {(r.a, r.b) for r in v.rules.links if r.source == "program"} >= {("UAV1", "UAV3")}


def _hand(uav: str, role: str, points) -> UavTrack:
    return UavTrack(uav, role, tuple(Waypoint(t, p) for t, p in points))


def _any_rule_findings(tracks, scene) -> list:
    rules = Rules(links=(LinkRule("UAV5", ANY_RELAY, 400.0, any_of=("UAV3", "UAV6")),))
    plan = Plan("hand", "s", {t.uav: t for t in tracks})
    return links.check(Context.build(plan, rules, scene))


def test_exact_gap_between_two_relays(scene6):
    """UAV5 flies east at 10 m/s; UAV3 hovers at x = 300, UAV6 at x = 1100: each covers it
    within 394 m, with a gap from x = 694 to 706 (t = 59.4 to 60.6 s), worst at x = 700, 400 m
    from both; where UAV6 lands (from t = 90 s) no relay serves it while UAV3 is down too."""
    uav5 = _hand("UAV5", "searcher", [(0.0, (100.0, 0.0, 50.0)), (100.0, (1100.0, 0.0, 50.0))])
    uav3 = _hand("UAV3", "relay", [(0.0, (300.0, 0.0, 50.0)), (100.0, (300.0, 0.0, 50.0))])
    uav6 = _hand("UAV6", "relay", [(0.0, (1100.0, 0.0, 50.0)), (100.0, (1100.0, 0.0, 50.0))])
    (d,) = _any_rule_findings([uav5, uav3, uav6], scene6)
    assert d.counterexample.window_s == pytest.approx((59.4, 60.6), abs=1e-9)
    worst = (d.counterexample.t_s, d.counterexample.value)
    assert worst == pytest.approx((60.0, 400.0))  # x = 700: 400 m from either relay
    down3 = _hand("UAV3", "relay", [(0.0, (300.0, 0.0, 0.0)), (100.0, (300.0, 0.0, 0.0))])
    land6 = _hand("UAV6", "relay", [(0.0, (1100.0, 0.0, 50.0)), (80.0, (1100.0, 0.0, 50.0)),
                                    (90.0, (1100.0, 0.0, 0.0)), (100.0, (1100.0, 0.0, 0.0))])  # fmt: skip
    found = _any_rule_findings([uav5, down3, land6], scene6)
    far, ground = sorted(found, key=lambda x: x.counterexample.t_s)
    assert far.counterexample.window_s == pytest.approx((0.0, 60.6), abs=1e-9)
    assert far.counterexample.extra["nearest_relay"] == "UAV6"
    assert far.counterexample.value == pytest.approx(1000.0)  # at t = 0, x = 100
    # UAV6 is below the airborne threshold (1e-6 m) 2e-7 s before it touches down
    assert ground.counterexample.window_s == pytest.approx((90.0, 100.0), abs=1e-6)
    assert "while no relay it may depend on" in ground.message


def _ctx_with_provisional(serves) -> Context:
    leg = [Waypoint(0.0, (0.0, 0.0, 0.0)), Waypoint(10.0, (0.0, 0.0, 60.0), provisional=True),
           Waypoint(20.0, (0.0, 0.0, 0.0))]  # fmt: skip
    tracks = {"UAV5": UavTrack("UAV5", "searcher", tuple(leg))}
    for r in ("UAV3", "UAV6"):
        tracks[r] = UavTrack(
            r, "relay", (Waypoint(0.0, (0.0, 0.0, 0.0)), Waypoint(20.0, (0.0, 0.0, 0.0)))
        )
    rules = Rules(
        links=(LinkRule("UAV5", ANY_RELAY, 400.0, any_of=("UAV3", "UAV6")),), relay_serves=serves
    )
    return Context.build(Plan("p", "s", tracks), rules, None)


def test_the_detour_allowance_goes_to_the_relay_that_follows():
    assert kept_for_detours(_ctx_with_provisional((("UAV6", "UAV5"),))) == {"UAV5", "UAV6"}
    assert kept_for_detours(_ctx_with_provisional(())) == {"UAV3", "UAV5", "UAV6"}  # a station


def test_flown_two_teams_keep_every_link_and_the_monitor_sees_a_lost_one(kb6, scene6):
    v = verify(mission(), "two.crf", scene6, kb6)
    res = simulate(
        v.plan, scene6, kb6, verification=Verification(v.verdict, v.plan.digest(), v.rules)
    )
    assert not [x for x in res.metrics["violations"] if x["code"] == "CRF-E401"]
    far = mission(relay2="relay UAV4 altitude 110 m", uav5=("goto (700, 150) altitude 70 m",),
                  map2="rect (400, 700) (550, 850)")  # fmt: skip
    v = verify(far, "two.crf", scene6, kb6)
    (d,) = _e401(v)
    rec = Verification(v.verdict, v.plan.digest(), v.rules)
    res = simulate(v.plan, scene6, kb6, verification=rec, allow_invalid=True)
    seen = [x for x in res.metrics["violations"] if x["code"] == "CRF-E401"]
    assert [x["uav"] for x in seen] == ["UAV5"] and "UAV5 -- a relay" in seen[0]["message"]
    # the plan is checked 6 m inside the limit: flown, the link is lost a little later, barely
    assert (
        d.counterexample.window_s[0] - 0.1 <= seen[0]["t_s"] <= d.counterexample.window_s[0] + 2.0
    )
