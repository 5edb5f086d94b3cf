"""The scene model: loading, stable JSON, knowledge queries, and golden bad files."""

from __future__ import annotations

import json

import pytest

from knowledge_base.geometry import Circle, Polygon, QuarterDisc
from knowledge_base.scene import SceneError, scene_to_json
from knowledge_base.scene_io import load_scene, scene_from_dict
from tests.support.paths import DATA as TEST_DATA

DATA = TEST_DATA / "scenes"
EXAMPLE = DATA / "good-example.json"
BAD = sorted(DATA.glob("bad/*.json"))


@pytest.fixture(scope="module")
def scene():
    return load_scene(EXAMPLE, fleet_ids=["UAV1", "UAV2", "UAV3"])


def test_example_loads_with_every_field(scene):
    assert scene.name == "scene-0007" and scene.seed == 7
    assert scene.geo_origin.lat == pytest.approx(34.259)
    assert [o.kind for o in scene.obstacles] == ["box", "cylinder", "wall"]
    assert scene.area.ceiling_m == 120
    assert scene.wind_zones[0].wind_mps == (12, -3, 0)
    assert scene.survivors[0].thermal == pytest.approx(0.91)


def test_json_round_trip_is_stable(scene):
    text = scene_to_json(scene)
    again = scene_from_dict(json.loads(text))
    assert again == scene
    assert scene_to_json(again) == text
    assert again.digest() == scene.digest() and scene.digest().startswith("sha256:")


def test_digest_changes_with_content(scene):
    d = json.loads(scene_to_json(scene))
    d["survivors"][0]["thermal"] = 0.92
    assert scene_from_dict(d).digest() != scene.digest()


def test_knowledge_queries(scene):
    assert [o.id for o in scene.known_obstacles()] == ["obstacle-1"]  # only the landmark
    assert scene.object_by_label("water tower").id == "obstacle-2"
    assert scene.object_by_label("water tower", known_only=True) is None
    assert scene.object_by_label("nothing") is None
    assert scene.known_wind_zones(94.9) == ()
    assert [w.id for w in scene.known_wind_zones(95)] == ["wind-1"]
    d = json.loads(scene_to_json(scene))
    d["known"] = {"obstacles": True, "wind_zones": True}
    full = scene_from_dict(d)
    assert len(full.known_obstacles()) == 3 and len(full.known_wind_zones(0)) == 1
    assert scene.uav_start("UAV3").position == (0, 25, 0)


def test_regions(scene):
    assert isinstance(scene.zone_region(), Circle) and scene.zone_region().radius == 500
    area = scene.area_region()
    assert isinstance(area, Polygon) and area.bounds() == (-1000, -1000, 1000, 1000)
    b = scene.sector_region("B")
    assert isinstance(b, QuarterDisc) and b.quadrant == "NW"
    assert scene.sector_region("SE").quadrant == "SE"
    assert scene.sector_region("E") is None
    assert scene.sector_label("NW") == "B"
    assert scene.base_area_region().contains(0, 50)


def test_custom_sector_names(scene):
    d = json.loads(scene_to_json(scene))
    d["zone"]["sectors"] = {"north": "NE", "west": "NW", "south": "SW", "east": "SE"}
    s = scene_from_dict(d)
    assert s.sector_region("west").quadrant == "NW" and s.sector_region("A") is None


def test_fleet_ids_are_checked():
    with pytest.raises(SceneError) as exc:
        load_scene(EXAMPLE, fleet_ids=["UAV1", "UAV2"])
    assert exc.value.problems == ["uavs[2].id: 'UAV3' is not a fleet UAV (fleet: UAV1, UAV2)"]


def test_unreadable_file(tmp_path):
    with pytest.raises(SceneError) as exc:
        load_scene(tmp_path / "missing.json")
    assert "cannot read the file" in exc.value.problems[0]


@pytest.mark.parametrize("path", BAD, ids=[p.stem for p in BAD])
def test_bad_scene_files_give_their_message(path):
    expected = path.with_suffix(".expected").read_text().strip()
    with pytest.raises(SceneError) as exc:
        load_scene(path)
    assert any(expected in p for p in exc.value.problems), exc.value.problems
    assert str(path) in str(exc.value)


def test_there_are_golden_bad_files():
    assert len(BAD) >= 20
