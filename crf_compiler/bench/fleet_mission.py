"""A hand-written nine-UAV mission for the `nine` fleet (issue 18), for benchmarks and tests
of the verifier and the runtime at N UAVs, independent of the planner: two mappers map the
zone's west and east halves; then four searchers sweep the zone in four strips, west to east;
three relays, each following its team (UAV3: UAV1 and UAV2 in the west; UAV6: UAV5 and UAV7
in the middle; UAV9: UAV4 and UAV8 in the east).

Every UAV flies at its own altitude where it could meet another: mappers 95 and 85 m, relays
104, 112 and 120 m, searchers' transits 60-80 m, neighbouring strips swept at 30 and 22 m.
All searchers lay lanes 40 m apart (the 22 m footprint's width less 10 %) so the two middle
searchers, which one relay follows, keep pace. It verifies on some generated scenes (seeds 0,
2 and 6 among 0-7), not all: a strip's start corner may put the middle searchers too far apart
for one relay (CRF-E402), or a half's mapping margin may leave the geofence."""

from __future__ import annotations

import math

NINE_ROLES = {"UAV1": "inspector", "UAV2": "searcher", "UAV3": "relay", "UAV4": "inspector",
              "UAV5": "searcher", "UAV6": "relay", "UAV7": "searcher", "UAV8": "searcher",
              "UAV9": "relay"}  # fmt: skip
NINE_SEED = 2  # a generated scene it verifies on and flies (refined) with no violation
_MAPPERS = (("UAV1", 95), ("UAV4", 85))
_SEARCHERS = (("UAV2", 30, 60), ("UAV5", 22, 70), ("UAV7", 30, 80), ("UAV8", 22, 60))
_RELAYS = (("UAV3", 104, "UAV1, UAV2"), ("UAV6", 112, "UAV5, UAV7"), ("UAV9", 120, "UAV4, UAV8"))


def strip(scene, k: int, n: int, arcs: int = 6) -> str:
    """The k-th of n equal-width strips (west to east) of the zone as a polygon inscribed in
    its circle (98 % of the radius, `arcs` chords along each side)."""
    (cx, cy), r = scene.zone.center, scene.zone.radius_m * 0.98
    xa, xb = cx - r + 2 * r * k / n, cx - r + 2 * r * (k + 1) / n
    xs = [xa + (xb - xa) * i / arcs for i in range(arcs + 1)]
    h = [math.sqrt(max(r * r - (x - cx) ** 2, 0.0)) for x in xs]
    pts = [(x, cy - y) for x, y in zip(xs, h, strict=True)]
    pts += [(x, cy + y) for x, y in zip(xs[::-1], h[::-1], strict=True)]
    return "polygon " + " ".join(f"({x:.0f}, {y:.0f})" for x, y in pts)


def _task(name: str, uav: str, actions, after: str | None = None) -> str:
    head = f"task {name} by {uav}" + (f" after {after}" if after else "")
    return f"\n{head} {{\n" + "".join(f"  {a}\n" for a in actions) + "}\n"


def nine_mission(scene) -> str:
    """The mission's text on `scene` (its zone gives the halves and strips)."""
    text = 'mission "nine-strips"\n\nfleet {\n'
    text += "".join(f"  {u} as {r}\n" for u, r in NINE_ROLES.items()) + "}\n"
    for m, (u, alt) in enumerate(_MAPPERS):
        scan = f"scan {strip(scene, m, 2, 8)} with scene pattern lawnmower altitude {alt} m"
        text += _task(f"map{m}", u, (f"takeoff {alt} m", scan, "return"))
    for k, (u, alt, up) in enumerate(_SEARCHERS):
        scan = (f"scan {strip(scene, k, 4)} with infrared pattern lawnmower altitude {alt} m "
                "spacing 40 m")  # fmt: skip
        text += _task(f"search{k}", u, (f"takeoff {up} m", scan, "return"),
                      after="map0.done and map1.done")  # fmt: skip
    for u, alt, served in _RELAYS:
        acts = (f"takeoff {alt} m", f"relay {served} altitude {alt} m", "return")
        text += _task(f"relay{u[3:]}", u, acts)
    return text


def nine_phases(repeats: int, fly: bool = True, seed: int = NINE_SEED) -> dict:
    """`crf bench speed`'s nine-UAV case: the mission on generate_scene(seed) with the `nine`
    fleet: medians of the verifier's phases in process, a cold `crf check --fleet nine`
    process, and (fly) one refined flight's real-time factor, with and without refinement."""
    import statistics
    import tempfile
    import time
    from pathlib import Path

    from crf_compiler.bench.speed import _fresh_runs_s
    from knowledge_base.generator import generate_scene
    from knowledge_base.kb import load_kb
    from knowledge_base.scene import scene_to_json
    from verifier import verify

    kb, scene = load_kb(fleet="nine"), generate_scene(seed, list(NINE_ROLES))
    text = nine_mission(scene)
    samples: dict[str, list[float]] = {}
    v = None
    for _ in range(repeats):
        t0 = time.perf_counter()
        v = verify(text, "nine.crf", scene, kb)
        samples.setdefault("verify", []).append(1000.0 * (time.perf_counter() - t0))
        for phase, ms in v.timings_ms.items():
            samples.setdefault(phase, []).append(ms)
    out: dict = {"seed": seed, "uavs": len(NINE_ROLES), "verdict": v.verdict,
                 "segments": v.plan.segment_count if v.plan else None,
                 "verify_ms": {k: round(statistics.median(s), 1) for k, s in samples.items()}}  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        mission, sc = Path(tmp) / "nine.crf", Path(tmp) / "scene.json"
        mission.write_text(text, encoding="utf-8")
        sc.write_text(scene_to_json(scene), encoding="utf-8")
        argv = ["-m", "crf_compiler.cli", "check", str(mission), "--scene", str(sc),
                "--fleet", "nine"]  # fmt: skip
        out["cold_check_s"] = round(statistics.median(_fresh_runs_s(argv, repeats)), 3)
    if fly and v.verdict == "valid":
        out["flight"] = {"refined": _fly(v, text, scene, kb, True),
                         "unrefined": _fly(v, text, scene, kb, False)}  # fmt: skip
    return out


def _fly(v, text: str, scene, kb, refined: bool) -> dict:
    """One flight of the verified plan: wall time, real-time factor, outcome."""
    import time

    from runtime import simulate
    from verifier.inflight.refine import make_refiner

    refine = make_refiner(text, "nine.crf", scene, kb) if refined else None
    t0 = time.perf_counter()
    sim = simulate(v.plan, scene, kb, verification=v, refine=refine)
    wall = time.perf_counter() - t0
    m = sim.metrics
    return {"simulate_s": round(wall, 2), "mission_time_s": m["mission_time_s"],
            "real_time_factor": round(m["mission_time_s"] / wall, 1), "success": m["success"],
            "violations": len(m["violations"]), "replans": m["replans"],
            "failsafes": m["failsafes"]}  # fmt: skip
