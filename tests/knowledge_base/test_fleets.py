"""Fleets as data: the shipped `six` and `nine` fleets, `load_kb(fleet=...)` with its errors and
digest, fleet order, and generated scenes with a pad per fleet UAV (spec/knowledge-base.md,
Fleet; spec/scene-format.md, the base-station row of Table 2)."""

from __future__ import annotations

import hashlib
import itertools
import math
import shutil
from pathlib import Path

import pytest

from knowledge_base.feasibility import feasibility_problems
from knowledge_base.generator import MAX_PADS, PADS, generate_scene, pads
from knowledge_base.kb import FleetError, KBError, builtin_kb_dir, fleet_names, load_kb
from knowledge_base.kb_model import fleet_order
from knowledge_base.scene import scene_to_json
from knowledge_base.scene_io import scene_from_dict

FLEETS = Path(str(builtin_kb_dir())) / "fleets"

SPEC_ROLES = {
    "six": {
        "inspector": ["UAV1", "UAV4"],
        "searcher": ["UAV2", "UAV5"],
        "relay": ["UAV3", "UAV6"],
    },
    "nine": {
        "inspector": ["UAV1", "UAV4"],
        "searcher": ["UAV2", "UAV5", "UAV7", "UAV8"],
        "relay": ["UAV3", "UAV6", "UAV9"],
    },
}

# Table 2's pads: UAV1-3, then the 4th UAV on in fleet order.
SPEC_PADS = [
    (0, -25), (0, 0), (0, 25),
    (-20, -25), (-20, 0), (-20, 25), (20, -25), (20, 0), (20, 25),
    (-40, -25), (-40, 0), (-40, 25), (40, -25), (40, 0), (40, 25),
]  # fmt: skip

# sha256 over scene_to_json(generate_scene(s)) for s in 0..29: the scenes every benchmark uses.
PAPER_SCENES_SHA256 = "9dd87a3faa904139fe7a6c4a706cbb89bf1758e22d9a2434de5321cce8777f36"


@pytest.fixture(scope="module")
def fleets():
    return {name: load_kb(fleet=name) for name in ("six", "nine")}


@pytest.mark.parametrize("name", ["six", "nine"])
def test_shipped_fleets_have_the_spec_ids_and_roles(name, fleets):
    kb = fleets[name]
    expected = SPEC_ROLES[name]
    ids = sorted((u for us in expected.values() for u in us), key=lambda u: int(u[3:]))
    assert kb.fleet_ids() == list(kb.fleet) == ids
    for role, members in expected.items():
        assert [u.id for u in kb.uavs_with_role(role)] == members
    assert kb.fleet_name == name


@pytest.mark.parametrize("name", ["six", "nine"])
def test_shipped_fleets_have_the_papers_numbers_per_uav(name, fleets, kb):
    paper = {u.role: u for u in kb.fleet.values()}
    for u in fleets[name].fleet.values():
        p = paper[u.role]
        assert (u.max_speed_mps, u.cruise_speed_mps, u.payload, u.duty, u.duty_band_m) == (
            p.max_speed_mps,
            p.cruise_speed_mps,
            p.payload,
            p.duty,
            p.duty_band_m,
        )
    # everything but the fleet is the built-in knowledge base
    other = fleets[name]
    assert (other.limits, other.rules, other.tactics, other.exemplars) == (
        kb.limits,
        kb.rules,
        kb.tactics,
        kb.exemplars,
    )


def test_the_built_in_knowledge_base_keeps_the_papers_three(kb):
    assert list(kb.fleet) == ["UAV1", "UAV2", "UAV3"] and kb.fleet_name is None
    for name in ("three", "paper"):
        same = load_kb(fleet=name)
        assert same.digest() == kb.digest() and same.fleet == kb.fleet
        assert same.canonical == kb.canonical
    assert load_kb().digest() == kb.digest()


def test_the_digest_changes_with_the_fleet_and_follows_its_content(fleets, kb, tmp_path):
    digests = {kb.digest(), fleets["six"].digest(), fleets["nine"].digest()}
    assert len(digests) == 3
    copy = tmp_path / "my-six.yaml"
    copy.write_text("# comments and layout are not content\n" + (FLEETS / "six.yaml").read_text())
    assert load_kb(fleet=copy).digest() == fleets["six"].digest()  # a Path is a file
    assert load_kb(fleet=str(copy)).digest() == fleets["six"].digest()
    copy.write_text((FLEETS / "six.yaml").read_text().replace("[10 m, 30 m]", "[10 m, 25 m]", 1))
    assert load_kb(fleet=copy).digest() not in digests


def test_a_fleet_goes_with_another_knowledge_base(tmp_path):
    kb_dir = tmp_path / "kb"
    shutil.copytree(builtin_kb_dir(), kb_dir)
    (kb_dir / "limits.yaml").write_text(
        (kb_dir / "limits.yaml").read_text().replace("endurance: 60 min", "endurance: 50 min")
    )
    kb = load_kb(kb_dir, fleet="nine")
    assert len(kb.fleet) == 9 and kb.limits.endurance_s == 50 * 60 and kb.source == str(kb_dir)


def test_fleet_names():
    names = fleet_names()
    assert names[:2] == ["three", "paper"] and {"six", "nine"} <= set(names)


def _bad(tmp_path, old: str, new: str, count: int = 1) -> Path:
    path = tmp_path / "bad-fleet.yaml"
    path.write_text((FLEETS / "six.yaml").read_text().replace(old, new, count))
    return path


@pytest.mark.parametrize(
    ("old", "new", "expected"),
    [
        ("  role: searcher\n", "", "UAV2.role: missing (required)"),
        ("role: relay", "role: medic", "UAV3.role: expected one of inspector, searcher, relay"),
        ("max_speed: 10 m/s", "max_speed: 10 furlongs", "UAV1.max_speed: expected a speed"),
        ("duty_band: [50 m, 100 m]", "duty_band: [50, 100 m]", "UAV1.duty_band"),
        ("payload: [comms]", "payload: [radio]", "UAV3.payload: expected a list of"),
        ("  duty:", "  dooty:", "UAV1.duty: missing (required)"),
    ],
)
def test_a_bad_fleet_file_names_the_file_and_the_field(tmp_path, old, new, expected):
    path = _bad(tmp_path, old, new)
    with pytest.raises(FleetError) as err:
        load_kb(fleet=path)
    assert isinstance(err.value, KBError)  # callers that catch KBError catch this too
    assert any(p.startswith(f"{path}: {expected}") for p in err.value.problems), err.value.problems


def test_every_problem_of_a_fleet_file_is_reported(tmp_path):
    path = tmp_path / "f.yaml"
    text = (FLEETS / "six.yaml").read_text()
    path.write_text(text.replace("role: relay", "role: medic").replace("10 m/s", "fast", 1))
    with pytest.raises(FleetError) as err:
        load_kb(fleet=path)
    assert [p.split(": ")[1] for p in err.value.problems] == [
        "UAV1.max_speed",
        "UAV3.role",
        "UAV6.role",
    ]


@pytest.mark.parametrize("content", ["", "- UAV1\n- UAV2\n", "UAV1: [inspector]\n", "a: b: c\n"])
def test_a_fleet_file_that_is_not_a_fleet(tmp_path, content):
    path = tmp_path / "f.yaml"
    path.write_text(content)
    with pytest.raises(FleetError) as err:
        load_kb(fleet=path)
    assert err.value.problems and all(p.startswith(f"{path}: ") for p in err.value.problems)


def test_an_unknown_fleet_name_lists_the_names(tmp_path):
    with pytest.raises(FleetError) as err:
        load_kb(fleet="seven")
    (problem,) = err.value.problems
    assert "unknown fleet 'seven'" in problem
    assert all(name in problem for name in ("three", "paper", "six", "nine"))
    for missing in (str(tmp_path / "none.yaml"), "fleets/none.yaml"):
        with pytest.raises(FleetError, match="no such fleet file"):
            load_kb(fleet=missing)
    with pytest.raises(FleetError, match="not a file"):
        load_kb(fleet=tmp_path)
    with pytest.raises(FleetError, match="empty fleet name"):
        load_kb(fleet="")


def test_fleet_order_is_numeric():
    ids = ["UAV10", "UAV2", "UAV1", "UAV9", "UAV11"]
    assert fleet_order(ids) == ["UAV1", "UAV2", "UAV9", "UAV10", "UAV11"]


def _fleet_file(path: Path, n: int, order=None) -> Path:
    roles = ("inspector", "searcher", "relay")
    payload = {"inspector": "scene", "searcher": "infrared", "relay": "comms"}
    lines = []
    for i in order or range(1, n + 1):
        role = roles[(i - 1) % 3]
        lines += [
            f"UAV{i}:",
            f"  role: {role}",
            "  max_speed: 10 m/s",
            f"  payload: [{payload[role]}]",
            "  duty: a test UAV",
            "  duty_band: [30 m, 100 m]",
        ]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_a_users_fleet_past_nine_is_in_numeric_order(tmp_path):
    order = [12, 3, 10, 1, 11, 2, 4, 5, 6, 7, 8, 9]
    kb = load_kb(fleet=_fleet_file(tmp_path / "twelve.yaml", 12, order))
    assert kb.fleet_ids() == list(kb.fleet) == [f"UAV{i}" for i in range(1, 13)]
    assert [u.id for u in kb.uavs_with_role("inspector")] == ["UAV1", "UAV4", "UAV7", "UAV10"]
    scene = generate_scene(3, kb.fleet_ids())
    assert [u.id for u in scene.uavs][-3:] == ["UAV10", "UAV11", "UAV12"]
    assert scene.uavs[9].position == (-40, -25, 0)


# ---- the generator: a pad per fleet UAV ----


def test_the_papers_scenes_stay_byte_identical():
    digest = hashlib.sha256()
    for seed in range(30):
        text = scene_to_json(generate_scene(seed))
        assert text == scene_to_json(generate_scene(seed, ["UAV1", "UAV2", "UAV3"]))
        digest.update(text.encode())
    assert digest.hexdigest() == PAPER_SCENES_SHA256
    assert pads() == PADS == pads(["UAV3", "UAV1", "UAV2"])


@pytest.mark.parametrize("name", ["six", "nine"])
@pytest.mark.parametrize("seed", [0, 7, 29])
def test_a_larger_fleets_scene_has_its_pads(name, seed, fleets):
    kb = fleets[name]
    scene = generate_scene(seed, kb.fleet_ids())
    assert [u.id for u in scene.uavs] == kb.fleet_ids()
    assert [u.position for u in scene.uavs] == [(x, y, 0) for x, y in SPEC_PADS[: len(kb.fleet)]]
    for u in scene.uavs:
        assert math.hypot(*u.position[:2]) < kb.limits.base_area_radius_m
    for a, b in itertools.combinations(scene.uavs, 2):
        assert math.dist(a.position, b.position) >= 20.0
    # the same site as the paper's scene; only the pads differ
    paper = generate_scene(seed)
    assert (scene.zone, scene.obstacles, scene.survivors, scene.wind_zones) == (
        paper.zone,
        paper.obstacles,
        paper.survivors,
        paper.wind_zones,
    )
    assert feasibility_problems(scene, kb.fleet_ids()) == []
    import json

    again = scene_from_dict(json.loads(scene_to_json(scene)), fleet_ids=kb.fleet_ids())
    assert again == scene


def test_all_fifteen_pads_are_feasible_and_no_more(tmp_path):
    ids = [f"UAV{i}" for i in range(1, MAX_PADS + 1)]
    scene = generate_scene(4, ids)
    assert [u.position[:2] for u in scene.uavs] == SPEC_PADS
    assert feasibility_problems(scene, ids) == []
    with pytest.raises(ValueError, match="16 UAVs; the generator lays at most 15 pads"):
        generate_scene(4, [*ids, "UAV16"])
    with pytest.raises(ValueError, match="no UAVs"):
        pads([])
    with pytest.raises(ValueError, match="repeat: UAV1"):
        pads(["UAV1", "UAV1"])


def test_a_six_uav_scene_is_not_a_three_uav_fleets(kb, fleets):
    scene = generate_scene(1, fleets["six"].fleet_ids())
    problems = feasibility_problems(scene, kb.fleet_ids())
    assert problems == [
        f"uavs[{i}].id: 'UAV{i + 1}' is not a fleet UAV (fleet: UAV1, UAV2, UAV3)"
        for i in (3, 4, 5)
    ]
    # a scene may hold fewer UAVs than the fleet: the paper's scene is fine for six
    assert feasibility_problems(generate_scene(1), fleets["six"].fleet_ids()) == []


@pytest.mark.parametrize("text", ["null\n", "# only a comment\n", ""])
def test_an_empty_kb_file_is_reported_at_the_document(tmp_path, text) -> None:
    """Found by the KB fuzz (`fleet.yaml` = `null`): the problem names its place."""
    root = tmp_path / "kb"
    shutil.copytree(builtin_kb_dir(), root)
    (root / "fleet.yaml").write_text(text)
    with pytest.raises(KBError) as err:
        load_kb(root)
    assert err.value.problems == [
        "fleet.yaml: the document: empty (the knowledge base needs its content)"
    ]
