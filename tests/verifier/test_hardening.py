"""Issue 20, items 2 and 3: short, plausible programs that crashed the verifier or ran without
bound now answer at once with a diagnostic at the value that cannot be flown."""

from __future__ import annotations

import pytest

from knowledge_base.generator import generate_scene
from tests.support.paths import EXAMPLES
from verifier import verify

INSPECTION = (EXAMPLES / "building-inspection.crf").read_text()
UNIFIED = (EXAMPLES / "unified-sar.crf").read_text()


@pytest.fixture(scope="module")
def scene():
    return generate_scene(7)


def _errors(text, scene, kb):
    v = verify(text, "probe.crf", scene, kb)
    assert all(d.span is not None and d.span.line >= 1 for d in v.diagnostics)
    return v.verdict, [(d.code, d.span.line, d.message) for d in v.diagnostics if d.is_error]


def _line_of(text: str, needle: str) -> int:
    return next(i for i, ln in enumerate(text.splitlines(), 1) if needle in ln)


def test_orbit_with_4294967296_laps_is_e103_at_the_orbit(scene, kb):
    text = INSPECTION.replace("laps 2", "laps 4294967296")
    verdict, errs = _errors(text, scene, kb)
    assert verdict == "invalid"
    assert [(c, ln) for c, ln, _ in errs] == [("CRF-E103", _line_of(text, "  orbit "))]
    assert "km of flight; UAV1 flies at most" in errs[0][2]


def test_orbit_with_2000_laps_is_e103_not_37_seconds_of_lowering(scene, kb):
    verdict, errs = _errors(INSPECTION.replace("laps 2", "laps 2000"), scene, kb)
    assert [c for c, _, _ in errs] == ["CRF-E103"]


def test_orbit_centre_500_km_away_is_e103_at_the_point(scene, kb):
    text = INSPECTION.replace("orbit center of zone radius", "orbit (300, 500000) radius")
    verdict, errs = _errors(text, scene, kb)
    assert errs == [("CRF-E103", _line_of(text, "orbit (300"),
                     "(300, 500000) lies 499000 m outside the operating area: no flight there can "
                     "be planned")]  # fmt: skip


def test_orbit_radius_of_4294967296_m_is_wider_than_the_area(scene, kb):
    verdict, errs = _errors(INSPECTION.replace("radius 60 m", "radius 4294967296 m"), scene, kb)
    assert (
        errs[0][0] == "CRF-E103" and "wider than the operating area (2000 m across)" in errs[0][2]
    )


def test_scan_at_3_m_needs_more_lanes_than_one_charge(scene, kb):
    text = UNIFIED.replace("altitude 30 m", "altitude 3 m")
    verdict, errs = _errors(text, scene, kb)
    assert [(c, ln) for c, ln, _ in errs] == [("CRF-E103", _line_of(text, "altitude 3 m"))]
    assert "km of lanes; UAV2 flies at most" in errs[0][2]


def test_scan_at_0_m_with_spacing_is_e103_not_zero_division(scene, kb):
    text = UNIFIED.replace("altitude 30 m", "altitude 0 m spacing 2 m")
    verdict, errs = _errors(text, scene, kb)
    assert [c for c, _, m in errs] == ["CRF-E103"]
    assert "scan altitude must be greater than zero" in errs[0][2]


def test_two_tasks_with_the_same_name_and_a_deadline_is_e102(scene, kb):
    text = INSPECTION.replace("task relaying by UAV3", "task inspect by UAV3")
    verdict, errs = _errors(text, scene, kb)
    assert (
        "CRF-E102",
        _line_of(text, "task inspect by UAV3"),
        "duplicate task name `inspect`",
    ) in [(c, ln, m) for c, ln, m in errs]


def test_zero_area_rect_is_e103(scene, kb):
    text = INSPECTION.replace("clearance >= 10 m", "avoid rect (0, 0) (0.000001, 0.000001)")
    verdict, errs = _errors(text, scene, kb)
    assert [(c, ln) for c, ln, _ in errs] == [("CRF-E103", _line_of(text, "avoid rect"))]
    assert errs[0][2].startswith("invalid rect")


def test_the_same_altitude_band_twice_verifies_as_once(scene, kb):
    band = "  altitude UAV1 in 50 m .. 90 m during inspect\n"
    once = INSPECTION.replace("  clearance >= 10 m\n", "  clearance >= 10 m\n" + band)
    twice = INSPECTION.replace("  clearance >= 10 m\n", "  clearance >= 10 m\n" + band + band)
    a, b = verify(once, "p.crf", scene, kb), verify(twice, "p.crf", scene, kb)
    assert a.verdict == b.verdict == "valid"

    def flown(v):  # positions and times (the spans of the actions move down one line)
        return {u: [(w.t_s, w.p) for w in tr.waypoints] for u, tr in v.plan.uavs.items()}

    assert flown(a) == flown(b)


def test_1000_tasks_each_waiting_on_the_next_lower_in_linear_steps(scene, kb):
    tasks = "".join(
        f"task t{i} by UAV1{f' after t{i - 1}.done' if i else ''} {{\n  hold 1 s\n}}\n"
        for i in range(1000)
    )
    v = verify(f'mission "chain"\nfleet {{\n  UAV1 as inspector\n}}\n{tasks}', "c.crf", scene, kb)
    assert v.verdict == "valid" and len(v.plan.tasks) == 1000


def test_a_check_that_fails_is_placed_in_the_program(scene, kb, monkeypatch):
    import verifier.checks.separation as separation

    def broken(ctx):
        raise RuntimeError("boom")

    monkeypatch.setattr(separation, "check", broken)  # a real defect, injected at one check
    v = verify(INSPECTION, "p.crf", scene, kb)
    u901 = [d for d in v.diagnostics if d.code == "CRF-U901"]
    assert v.verdict == "unknown" and u901
    assert u901[0].span.line == 1 and u901[0].span.column == 1


def test_scan_with_a_spacing_of_0_0000001_m_is_e103_not_a_hang(scene, kb):
    text = UNIFIED.replace("altitude 30 m", "altitude 30 m spacing 0.0000001 m")
    verdict, errs = _errors(text, scene, kb)
    assert [(c, ln) for c, ln, _ in errs] == [("CRF-E103", _line_of(text, "spacing 0.0000001"))]
    assert "km of lanes" in errs[0][2]


def test_scan_at_1000000000_m_is_e103_not_an_exabyte_raster(scene, kb):
    text = UNIFIED.replace("altitude 30 m", "altitude 1000000000 m")
    verdict, errs = _errors(text, scene, kb)
    assert ("CRF-E103", _line_of(text, "altitude 1000000000 m")) in [(c, ln) for c, ln, _ in errs]
    assert any("higher than the operating area is wide" in m for _, _, m in errs)


def _kb_with_limit(tmp_path, key: str, value: str):
    """The built-in KB with one line of limits.yaml changed, loaded as `--kb DIR` would."""
    import shutil

    from knowledge_base.kb import builtin_kb_dir, load_kb

    d = tmp_path / "kb"
    shutil.copytree(builtin_kb_dir(), d)
    lines = (d / "limits.yaml").read_text(encoding="utf-8").splitlines()
    lines = [f"{key}: {value}" if ln.startswith(f"{key}:") else ln for ln in lines]
    (d / "limits.yaml").write_text("\n".join(lines) + "\n", encoding="utf-8")
    return load_kb(d)


def test_a_kb_lane_overlap_of_99_percent_is_e103_at_each_scan_not_a_long_lowering(scene, tmp_path):
    # The default spacing (the KB's overlap) bounds the lanes as a stated one does: 99 % took
    # 26 s to lower and gave E203s; 99.9 % ran out of memory or time.
    kb = _kb_with_limit(tmp_path, "lane_overlap", "99 %")
    verdict, errs = _errors(UNIFIED, scene, kb)
    assert verdict == "invalid"
    assert [(c, ln) for c, ln, _ in errs] == [
        ("CRF-E103", _line_of(UNIFIED, "scan zone with scene")),
        ("CRF-E103", _line_of(UNIFIED, "scan zone with infrared")),
    ]
    assert errs[1][2] == (
        "scanning this region at 30 m needs at least 654 km of lanes; UAV2 flies at most 36 km "
        "on one charge"
    )


def test_the_mapped_raster_of_a_plan_flown_100_km_out_keeps_to_the_area(scene):
    # A KB mapping margin of 100 km made the unified plan's mapping run 100 km out: its raster
    # asked for 75.5 GiB. Cells beyond the area (grown by the ceiling and 10 m) are not needed.
    from verifier.geometry.raster import MappedRaster
    from verifier.plan import Plan, UavTrack, Waypoint

    far = (
        Waypoint(0.0, (0.0, -25.0, 0.0), "off"),
        Waypoint(30.0, (0.0, -25.0, 100.0), "scene"),
        Waypoint(10030.0, (-100000.0, -25.0, 100.0), "scene"),
    )
    plan = Plan("far", scene.name, {"UAV1": UavTrack("UAV1", "inspector", far)})
    raster = MappedRaster.from_plan(plan, scene)
    assert (raster.xmin, raster.nx, raster.ny) == (-1130.0, 620, 123)  # was 50_055 x 123
    # the cell at x = -500 is wholly in the 100 m footprint once the UAV is past x = -400
    assert raster.mapped_time(-500.0, -25.0) == pytest.approx(
        30.0 + 10000.0 * 400 / 100000, abs=0.01
    )
    assert raster.mapped_time(-5000.0, -25.0) == float("inf")  # outside: never mapped
