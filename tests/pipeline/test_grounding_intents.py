"""Grounding: the paper's utterances and variants to intents; unclear references ask."""

from __future__ import annotations

import json

import pytest

from crf_compiler.grounding.context import (
    AnnotationError,
    ContextPackage,
    DialogueTurn,
    annotations_from_json,
    load_annotations,
    world_state_from_scene,
)
from crf_compiler.grounding.intent import Clarification, Intent, IntentError, intent_from_xml
from crf_compiler.grounding.rules import RulesGrounder
from knowledge_base.scene_io import scene_from_dict

SCENE = {
    "format": "crf-scene/1",
    "name": "grounding-test",
    "area": {"min": [-1000, -1000], "max": [1000, 1000], "ceiling_m": 120},
    "base": {"position": [0, 0, 0]},
    "zone": {
        "center": [480, 430],
        "radius_m": 500,
        "sectors": {"A": "NE", "B": "NW", "C": "SW", "D": "SE"},
    },
    "uavs": [
        {"id": "UAV1", "position": [0, -25, 0]},
        {"id": "UAV2", "position": [0, 0, 0]},
        {"id": "UAV3", "position": [0, 25, 0]},
    ],
    "obstacles": [
        {
            "id": "obstacle-1",
            "kind": "box",
            "center": [610, 380],
            "size_m": [30, 20],
            "height_m": 32,
            "yaw_deg": 15,
            "label": "collapsed building, red roof",
            "known": True,
        },
        {
            "id": "obstacle-2",
            "kind": "cylinder",
            "center": [420, 520],
            "radius_m": 12,
            "height_m": 45,
            "label": "water tower",
            "known": True,
        },
        {
            "id": "obstacle-3",
            "kind": "box",
            "center": [300, 600],
            "size_m": [20, 20],
            "height_m": 20,
            "label": "school building, blue roof",
            "known": True,
        },
        {
            "id": "obstacle-4",
            "kind": "wall",
            "start": [300, 300],
            "end": [360, 340],
            "thickness_m": 3,
            "height_m": 18,
            "label": "hospital wall",
        },
    ],
    "survivors": [{"id": "survivor-1", "position": [530, 300, 0], "thermal": 0.91}],
    "wind_zones": [],
    "known": {"obstacles": False, "wind_zones": False},
}


@pytest.fixture(scope="module")
def scene():
    return scene_from_dict(SCENE)


def ground(text, scene, kb, marks=(), history=()):
    ctx = ContextPackage(text, world_state_from_scene(scene, kb), tuple(marks), tuple(history))
    return RulesGrounder(kb).ground(ctx)


def kinds(intent: Intent) -> list[str]:
    return [c.kind for c in intent.constraints]


def test_the_unified_mission(scene, kb):
    it = ground(
        "map the zone, then search it for survivors with thermal, keep a relay link", scene, kb
    )
    assert isinstance(it, Intent)
    assert it.task_type == "map_and_search"
    assert it.target.kind == "zone" and it.spatial_context.region == "zone"
    assert kinds(it) == ["use_thermal_imaging", "keep_relay_link"]


@pytest.mark.parametrize(
    "text",
    [
        "Map the disaster zone, then search it for survivors with thermal imaging.",
        "map the disaster zone, then search it for some items with thermal imaging",  # ASR output
        "Survey the zone and look for victims using infrared, keep comms to base",
    ],
)
def test_variants_of_the_unified_mission(scene, kb, text):
    it = ground(text, scene, kb)
    assert isinstance(it, Intent), it
    assert it.task_type == "map_and_search"
    assert "use_thermal_imaging" in kinds(it)


def test_red_roofed_building_resolves_to_its_object(scene, kb):
    it = ground("Inspect the red-roofed building", scene, kb)
    assert it.task_type == "inspect"
    assert it.target.object_id == "obstacle-1"
    assert it.target.region == 'object "collapsed building, red roof"'
    assert it.target.coordinates == (610.0, 380.0)


@pytest.mark.parametrize(
    "text,sector",
    [
        ("search area B for survivors", "sector B"),
        ("search sector C with thermal", "sector C"),
        ("search the north-west quadrant for survivors", "sector B"),
        ("search the south east quadrant", "sector D"),
        ("search the NE quadrant", "sector A"),
    ],
)
def test_sectors_and_quadrants(scene, kb, text, sector):
    it = ground(text, scene, kb)
    assert isinstance(it, Intent), it
    assert it.task_type == "search"
    assert it.spatial_context.region == sector


def test_avoid_and_relay_constraints(scene, kb):
    it = ground(
        "Search the zone for survivors with thermal, avoid the north-west quadrant "
        "and keep a relay link",
        scene,
        kb,
    )
    avoid = it.of_kind("avoid")
    assert [c.value for c in avoid] == ["sector B"]
    assert it.spatial_context.region == "zone"  # the avoided sector is not the task's scope
    assert it.has("keep_relay_link") and it.has("use_thermal_imaging")


def test_urgency_sets_priority(scene, kb):
    assert ground("urgent: search sector A for survivors", scene, kb).priority == "high"
    assert ground("search sector A for survivors", scene, kb).priority == "normal"


@pytest.mark.parametrize(
    "text,expect",
    [
        ("inspect the building", "red roof"),  # two buildings: ask which
        (
            "inspect the hospital",
            "known objects",
        ),  # hidden (not known before flight): never guessed
        ("search sector F", "no 'sector F'"),
        ("search the north part of the zone", "two sectors"),
        ("please do something", "could not tell the task"),
        ("orbit the area I marked", "none came with the request"),
        ("keep a relay station at (300, 200)", "A relay serves the UAVs"),
    ],
)
def test_ambiguous_or_unknown_references_ask(scene, kb, text, expect):
    answer = ground(text, scene, kb)
    assert isinstance(answer, Clarification), answer
    assert expect in answer.question


def test_marks_ground_to_regions_and_points(scene, kb):
    marks = annotations_from_json(
        {
            "marks": [
                {
                    "id": "m1",
                    "kind": "circle",
                    "center": [500, 500],
                    "radius_m": 80,
                    "label": "smoke",
                },
            ]
        }
    )
    it = ground("search the marked area with thermal", scene, kb, marks)
    assert it.target.kind == "region"
    assert it.spatial_context.region == "circle (500, 500) radius 80 m"
    two = annotations_from_json(
        [
            {"id": "m1", "kind": "point", "center": [500, 500]},
            {"id": "m2", "kind": "point", "center": [600, 300], "label": "collapsed bridge"},
        ]
    )
    assert isinstance(ground("inspect the marked point", scene, kb, two), Clarification)
    it = ground("inspect the marked collapsed bridge", scene, kb, two)
    assert it.target.kind == "point" and it.target.coordinates == (600.0, 300.0)


def test_pronoun_uses_the_dialogue_history(scene, kb):
    first = ground("search sector C for survivors", scene, kb)
    history = (
        DialogueTurn("operator", "search sector C for survivors"),
        DialogueTurn("system", "planned", first.to_xml()),
    )
    it = ground("now map there", scene, kb, history=history)
    assert it.task_type == "map" and it.spatial_context.region == "sector C"


def test_intent_xml_round_trip(scene, kb):
    it = ground("Inspect the water tower with thermal, keep UAV3 above 80 m", scene, kb)
    xml = it.to_xml()
    assert "<task_type>inspect</task_type>" in xml and "<object_id>obstacle-2</object_id>" in xml
    assert intent_from_xml(xml) == it
    alt = it.of_kind("altitude")[0]
    assert (alt.uav, alt.op, alt.amount) == ("UAV3", ">=", 80.0)


@pytest.mark.parametrize(
    "xml,where",
    [
        ("<intent><task_type>dance</task_type></intent>", "spatial_context"),
        (
            "<intent><task_type>dance</task_type><target kind='zone'><region>zone</region></target>"
            "<spatial_context region='zone'/></intent>",
            "task_type",
        ),
        (
            "<intent><task_type>map</task_type><target kind='zone'><region>zone</region></target>"
            "<constraints><constraint kind='altitude'/></constraints>"
            "<spatial_context region='zone'/></intent>",
            "uav",
        ),
        ("<intent>", "not well-formed"),
    ],
)
def test_bad_intent_xml_is_named(xml, where):
    with pytest.raises(IntentError, match=where):
        intent_from_xml(xml)


def test_annotation_file_validation(tmp_path):
    bad = tmp_path / "marks.json"
    bad.write_text(
        json.dumps(
            {
                "marks": [
                    {"kind": "circle", "center": [1, "x"], "radius_m": 10},
                    {"kind": "polygon", "vertices": [[0, 0], [10, 10], [10, 0], [0, 20]]},
                    {"kind": "square"},
                    {"kind": "circle", "center": [5000, 0], "radius_m": -1},
                ]
            }
        )
    )
    with pytest.raises(AnnotationError) as err:
        load_annotations(bad, (-1000, -1000, 1000, 1000))
    text = str(err.value)
    assert "marks[0].center[1]: expected a number" in text
    assert "marks[1].vertices: the polygon crosses itself" in text
    assert "marks[2].kind" in text
    assert "marks[3].radius_m: must be positive" in text
    good = tmp_path / "ok.json"
    good.write_text(json.dumps([{"kind": "polygon", "vertices": [[0, 0], [0, 10], [10, 10]]}]))
    (poly,) = load_annotations(good)
    assert poly.points == ((10.0, 10.0), (0.0, 10.0), (0.0, 0.0))  # made counter-clockwise
    (tmp_path / "broken.json").write_text("{")
    with pytest.raises(AnnotationError, match="not JSON"):
        load_annotations(tmp_path / "broken.json")


def test_an_llm_grounders_intent_is_checked_against_the_scene(scene, kb):
    from crf_compiler.grounding.intent import SpatialContext, Target
    from crf_compiler.grounding.places import check_intent, scene_facts

    facts = scene_facts(scene, kb)
    ghost = Intent(
        "inspect",
        Target("object", "obstacle-4", "hospital wall", (0.0, 0.0), 'object "hospital wall"'),
        SpatialContext("zone"),
    )
    q = check_intent(ghost, facts)  # obstacle-4 exists but is not known before flight
    assert isinstance(q, Clarification) and "hospital wall" in q.question
    bad_sector = Intent("search", Target("sector", region="sector Q"), SpatialContext("sector Q"))
    assert "sector Q" in check_intent(bad_sector, facts).question
    good = ground("search sector B", scene, kb)
    assert check_intent(good, facts) is None


def test_an_annotations_file_that_is_not_utf8_or_unbounded_is_an_annotation_error(tmp_path):
    bad = tmp_path / "marks.json"
    bad.write_bytes(b'{"marks": [\n  "\xff"]}')
    with pytest.raises(AnnotationError) as err:
        load_annotations(bad)
    assert err.value.problems == [f"{bad}: line 2 column 4: not UTF-8 text (byte 0xff)"]
    with pytest.raises(AnnotationError) as err:
        load_annotations("/dev/zero")
    assert err.value.problems == ["/dev/zero: the file is larger than the 16 MiB limit"]
    bad.write_text('{"marks": [], "marks": [{"kind": "point"}]}')  # the last would win
    with pytest.raises(AnnotationError) as err:
        load_annotations(bad)
    assert err.value.problems == [
        f'{bad}: the document: the key "marks" is given twice in one object (list, then list)'
    ]


def test_marks_are_bounded_in_number_and_points_before_the_quadratic_crossing_test():
    from crf_compiler.grounding.context import annotations_from_json

    square = [[0, 0], [10, 0], [10, 10], [0, 10]]
    many = [square[k % 4] if k < 4 else [10 - 10 * k / 600, 10] for k in range(601)]
    with pytest.raises(AnnotationError) as err:
        annotations_from_json([{"kind": "polygon", "vertices": many}])
    assert err.value.problems == [
        "marks[0].vertices: 601 points, more than the 500 a mark may have"
    ]
    with pytest.raises(AnnotationError) as err:
        annotations_from_json([{"kind": "point", "center": [1, 2]}] * 51)
    assert err.value.problems == ["marks: 51 marks, more than the 50 allowed"]
    assert len(annotations_from_json([{"kind": "polygon", "vertices": square}] * 50)) == 50
