"""The knowledge base: built-in data as typed SI values, validation messages, digest, exemplars."""

from __future__ import annotations

import shutil

import pytest

from knowledge_base.kb import KBError, builtin_kb_dir, load_kb
from knowledge_base.units import UnitError, parse_quantity
from tests.support.paths import DATA

BAD = sorted(p for p in (DATA / "kb" / "bad").iterdir() if p.is_dir())


def test_fleet_is_table_3(kb):
    assert sorted(kb.fleet) == ["UAV1", "UAV2", "UAV3"]
    u1, u2, u3 = kb.fleet["UAV1"], kb.fleet["UAV2"], kb.fleet["UAV3"]
    assert (u1.role, u2.role, u3.role) == ("inspector", "searcher", "relay")
    assert (u1.payload, u2.payload, u3.payload) == (("scene",), ("infrared",), ("comms",))
    assert (
        u1.duty_band_m == (50, 100) and u2.duty_band_m == (10, 30) and u3.duty_band_m == (30, 120)
    )
    assert all(u.max_speed_mps == 10 and u.cruise_speed_mps == 9.5 for u in kb.fleet.values())
    assert u2.has("infrared") and not u2.has("scene")
    assert [u.id for u in kb.uavs_with_role("relay")] == ["UAV3"]


def test_limits_are_the_spec_numbers_in_si(kb):
    lim = kb.limits
    assert lim.cruise_speed_mps == 9.5 and lim.max_speed_mps == 10
    assert (lim.climb_rate_mps, lim.descent_rate_mps, lim.accel_mps2) == (3, 2, 2)
    assert lim.endurance_s == 3600 and lim.reserve_fraction == pytest.approx(0.1)
    assert lim.usable_endurance_s == pytest.approx(3240)
    assert lim.footprint_radius_m("scene", 100) == pytest.approx(100)
    assert lim.footprint_radius_m("infrared", 30) == pytest.approx(30)
    assert lim.lane_overlap == pytest.approx(0.1)
    assert lim.lane_spacing_m("infrared", 30) == pytest.approx(54)
    assert lim.detection_threshold == 0.5
    assert lim.sensors["scene"].maps and not lim.sensors["infrared"].maps
    assert (lim.airframe_radius_m, lim.tracking_margin_m, lim.collision_distance_m) == (0.5, 3, 1)
    assert lim.default_clearance_m == 5 and lim.obstacle_distance_m == pytest.approx(8.5)
    assert lim.uav_distance_m == pytest.approx(7)
    assert lim.safe_transit_altitude_m == 60 and lim.mapping_margin_m == 30
    assert lim.detour_allowance_s == 180 and lim.base_area_radius_m == 50
    assert (lim.relay_link_m, lim.relay_base_m) == (400, 1000)


def test_rules_objectives_tactics(kb):
    assert [r.id for r in kb.rules] == [1, 2, 3, 4, 5, 6, 7]
    assert kb.rule(3).name == "relay-link" and "CRF-E401" in kb.rule(3).codes
    cover = {o.name: o for o in kb.objectives}
    assert (
        cover["mapping"].min_coverage == pytest.approx(0.95) and cover["mapping"].sensor == "scene"
    )
    assert cover["searching"].sensor == "infrared"
    names = {t.name for t in kb.tactics}
    for needed in (
        "wide-area-lawnmower-search",
        "perimeter-sweep",
        "spiral-search",
        "building-orbit-inspection",
        "fixed-relay-station",
        "moving-relay",
        "pipelined-map-and-search",
    ):
        assert needed in names


def test_exemplars_have_reasoning_and_programs(kb):
    assert len(kb.exemplars) >= 2
    for ex in kb.exemplars:
        assert ex.program.startswith("mission ")
        assert all(
            (
                ex.reasoning.analyze,
                ex.reasoning.retrieve,
                ex.reasoning.assign,
                ex.reasoning.sequence,
            )
        )
        assert isinstance(ex.scene_seed, int)


def test_every_exemplar_program_parses(kb):
    from dsl import parse
    from knowledge_base.generator import generate_scene
    from verifier import resolve

    for ex in kb.exemplars:
        program = parse(ex.program, ex.program_file).program
        resolved = resolve(program, generate_scene(ex.scene_seed), kb)
        errors = [d for d in resolved.diagnostics if d.code.startswith("CRF-E")]
        assert not errors, (ex.id, errors)


@pytest.mark.slow
@pytest.mark.parametrize(
    "exemplar_id", ["unified-sar", "search-avoid-sector", "building-inspection"]
)
def test_every_exemplar_verifies_against_its_scene(kb, exemplar_id):
    """The spec: every exemplar program compiles and verifies against its scene."""
    verifier = pytest.importorskip("verifier")
    from knowledge_base.generator import generate_scene

    ex = kb.exemplar(exemplar_id)
    result = verifier.verify(ex.program, ex.program_file, generate_scene(ex.scene_seed), kb)
    assert result.verdict == "valid", [(d.code, d.message) for d in result.diagnostics]


def test_exemplar_ids_are_listed_for_the_slow_test(kb):
    assert sorted(e.id for e in kb.exemplars) == sorted(
        ["unified-sar", "search-avoid-sector", "building-inspection"]
    )


def test_digest_is_stable_and_content_sensitive(kb, tmp_path):
    assert kb.digest() == load_kb().digest() and kb.digest().startswith("sha256:")
    copy = tmp_path / "kb"
    shutil.copytree(builtin_kb_dir(), copy)
    assert load_kb(copy).digest() == kb.digest()  # same content, same digest
    limits = copy / "limits.yaml"
    limits.write_text(limits.read_text() + "\n# a comment changes nothing\n")
    assert load_kb(copy).digest() == kb.digest()
    limits.write_text(limits.read_text().replace("relay_link: 400 m", "relay_link: 350 m"))
    changed = load_kb(copy)
    assert changed.limits.relay_link_m == 350 and changed.digest() != kb.digest()


def test_builtin_is_read_through_importlib_resources():
    root = builtin_kb_dir()
    assert (root / "fleet.yaml").is_file()


@pytest.mark.parametrize("case", BAD, ids=[p.name for p in BAD])
def test_bad_kb_files_give_their_message(case, tmp_path):
    kb_dir = tmp_path / "kb"
    shutil.copytree(builtin_kb_dir(), kb_dir)
    for f in case.rglob("*"):
        if f.is_file() and f.name != "expected.txt":
            shutil.copy(f, kb_dir / f.relative_to(case))
    expected = (case / "expected.txt").read_text().strip()
    with pytest.raises(KBError) as exc:
        load_kb(kb_dir)
    assert any(expected in p for p in exc.value.problems), exc.value.problems


def test_not_a_directory(tmp_path):
    with pytest.raises(KBError, match="not a knowledge-base directory"):
        load_kb(tmp_path / "nope")


@pytest.mark.parametrize(
    "text, kind, si",
    [
        ("9.5 m/s", "speed", 9.5),
        ("36 km/h", "speed", 10),
        ("60 min", "time", 3600),
        ("2 m/s^2", "acceleration", 2),
        ("10 %", "fraction", 0.1),
        ("1 km", "length", 1000),
        ("90 deg", "angle", 1.5707963267948966),
    ],
)
def test_units(text, kind, si):
    assert parse_quantity(text, kind) == pytest.approx(si)


@pytest.mark.parametrize("value", ["10", 10, "10 s", "ten m/s", True, None])
def test_unit_errors(value):
    with pytest.raises(UnitError):
        parse_quantity(value, "speed")
