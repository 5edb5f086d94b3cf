"""QGroundControl export and the `crf simulate` / `crf export` commands."""

from __future__ import annotations

import dataclasses
import json
import math

import pytest
from click.testing import CliRunner

from crf_compiler.cli import cli
from knowledge_base.kb import load_kb
from knowledge_base.scene import scene_to_json
from runtime.qgc import ExportError, enu_to_geodetic, export_qgc
from tests.support.runtime_plans import plan_of, scene, track, verified


def on_scene(plan, sc):
    """The plan as `crf compile` would stamp it: verified on this scene and the built-in KB."""
    return dataclasses.replace(plan, hashes={"scene": sc.digest(), "kb": load_kb().digest()})


@pytest.fixture
def plan():
    return on_scene(
        plan_of(
            track("UAV1", "inspector", (0, -25), 100.0, [(400, -25), (400, 300)], sensor="scene"),
            track("UAV3", "relay", (0, 25), 110.0, [(200, 25)]),
            track("UAV2", "searcher", (0, 0), 0.0, []),
        ),
        scene(),
    )


def test_qgc_files_follow_the_plan_format(plan, tmp_path):
    sc = scene()
    files = export_qgc(plan, sc, tmp_path, verified(plan)).files
    # UAV2 never takes off
    assert [f.name for f in files] == ["UAV1.plan", "UAV3.plan", "WARNINGS.txt"]
    doc = json.loads(files[0].read_text())
    assert (
        doc["fileType"] == "Plan"
        and doc["version"] == 1
        and doc["groundStation"] == "QGroundControl"
    )
    mission = doc["mission"]
    assert (
        mission["version"] == 2
        and mission["vehicleType"] == 2
        and len(mission["plannedHomePosition"]) == 3
    )
    for n, it in enumerate(mission["items"], 1):
        assert it["type"] == "SimpleItem" and it["doJumpId"] == n and len(it["params"]) == 7
    items = [i for i in mission["items"] if i["command"] != 178]  # speed changes aside
    # take-off (the climb ramp as a few vertical legs), the corners, land
    assert items[0]["command"] == 22 and items[-1]["command"] == 21
    assert {i["command"] for i in items[1:-1]} == {16}
    for it in items:
        assert it["frame"] == 3 and it["params"][6] == it["Altitude"]
    assert max(i["params"][6] for i in items) == 100.0 and items[-1]["params"][6] == 0.0
    lat0, lon0 = sc.geo_origin.lat, sc.geo_origin.lon
    corner = max((i["params"] for i in items), key=lambda p: p[5])  # (400, -25, 100)
    assert corner[4] < lat0 and corner[5] > lon0
    # 400 m east at 34.26 N is about 0.00435 deg of longitude
    assert (corner[5] - lon0) * 111320 * math.cos(math.radians(lat0)) == pytest.approx(
        400.0, rel=2e-3
    )
    fence = doc["geoFence"]["polygons"][0]
    assert fence["inclusion"] is True and len(fence["polygon"]) == 4
    assert doc["rallyPoints"]["points"][0][:2] == pytest.approx([lat0, lon0])


def test_enu_round_numbers():
    lat, lon = enu_to_geodetic(0.0, 1000.0, (0.0, 0.0, 0.0))
    assert lat == pytest.approx(1000 / 110574.3, rel=1e-4) and lon == 0.0


def test_export_needs_geo_origin(plan, tmp_path):
    with pytest.raises(ExportError, match="geo_origin"):
        export_qgc(plan, scene(geo_origin=None), tmp_path, verified(plan))


@pytest.mark.parametrize("lat", [90.0, -90.0, 89.9999, 85.0])
def test_export_refuses_a_geo_origin_so_near_a_pole_that_the_flat_frame_fails(plan, tmp_path, lat):
    # at 90 the longitudes were -1.4e14 deg and the latitudes below -90; at 85 the flat frame
    # is 2 m off the Earth at the area's corners
    sc = scene(geo_origin={"lat": lat, "lon": 0.0, "alt_m": 0.0})
    with pytest.raises(
        ExportError,
        match=rf"^geo_origin.lat {lat:g}: this near a pole the scene's flat frame is [0-9.e+]+ m off the Earth at the area's corners \(at most 1 m is exported\)$",
    ):
        export_qgc(on_scene(plan, sc), sc, tmp_path, verified(on_scene(plan, sc)))
    assert not any(tmp_path.iterdir())


def test_placement_error_of_the_flat_frame():
    from runtime.qgc import placement_error_m

    assert placement_error_m(1000.0, 1000.0, (34.259, 108.942, 0.0)) == pytest.approx(
        0.12, abs=0.01
    )
    assert placement_error_m(1000.0, 1000.0, (80.0, 10.0, 0.0)) == pytest.approx(0.99, abs=0.01)
    assert placement_error_m(1000.0, 1000.0, (0.0, 0.0, 0.0)) < 1e-3


def test_export_across_the_antimeridian_writes_longitudes_in_range(plan, tmp_path):
    sc = scene(geo_origin={"lat": 0.0, "lon": 180.0, "alt_m": 0.0})
    stamped = on_scene(plan, sc)
    files = export_qgc(stamped, sc, tmp_path, verified(stamped)).files
    doc = json.loads(files[0].read_text())
    lons = [i["params"][5] for i in doc["mission"]["items"] if i["params"][5] is not None]
    lons += [q[1] for q in doc["geoFence"]["polygons"][0]["polygon"]]
    assert all(-180.0 <= lon < 180.0 for lon in lons)  # 180.009 before
    assert max(lons) > 179.99 and min(lons) < -179.99


def _files(tmp_path, plan, sc):
    p, s = tmp_path / "plan.json", tmp_path / "scene.json"
    p.write_text(plan.dumps())
    s.write_text(scene_to_json(sc))
    return p, s


def test_cli_export_and_errors(plan, tmp_path):
    p, s = _files(tmp_path, plan, scene())
    rec = tmp_path / "record.json"
    rec.write_text(json.dumps({"verdict": "valid", "plan_hash": plan.digest()}))
    q = ["--qgc", str(tmp_path / "q"), "--record", str(rec)]
    r = CliRunner().invoke(cli, ["export", str(p), "--scene", str(s), *q])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "q" / "UAV1.plan").exists()
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "crf-plan/1", "uavs": {}}')
    r = CliRunner().invoke(cli, ["export", str(bad), "--scene", str(s), *q])
    assert r.exit_code == 1 and "not a crf-plan/1 plan" in r.output


def test_cli_simulate_plan(tmp_path):
    plan = plan_of(track("UAV2", "searcher", (0, 0), 15.0, [], hover_s=3.0))
    p, s = _files(tmp_path, plan, scene())
    out = tmp_path / "out"
    runner = CliRunner()
    r = runner.invoke(cli, ["simulate", "--plan", str(p), "--scene", str(s), "--out", str(out)])
    assert r.exit_code == 1 and "may not fly" in r.output  # no verification record
    rec = tmp_path / "record.json"
    rec.write_text(json.dumps({"verdict": "valid", "plan_digest": verified(plan).plan_digest}))
    r = runner.invoke(
        cli,
        [
            "simulate",
            "--plan",
            str(p),
            "--record",
            str(rec),
            "--scene",
            str(s),
            "--out",
            str(out),
            "--format",
            "json",
            "--seed",
            "4",
        ],
    )
    assert r.exit_code == 0, r.output
    m = json.loads(r.stdout)
    assert m["success"] and m["seed"] == 4 and m["verified"]
    for name in ("metrics.json", "trace.jsonl", "trajectories.png", "coverage.png", "links.png"):
        assert (out / name).exists()
    lines = [json.loads(x) for x in (out / "trace.jsonl").read_text().splitlines()]
    assert lines[0]["kind"] == "header" and lines[-1]["kind"] == "end"
    r = runner.invoke(
        cli,
        [
            "simulate",
            "--plan",
            str(p),
            "--scene",
            str(s),
            "--out",
            str(tmp_path / "o2"),
            "--allow-invalid",
            "--no-plots",
        ],
    )
    assert r.exit_code == 0 and "UNVERIFIED" in r.output
    assert (tmp_path / "o2" / "UNVERIFIED.txt").exists()


def test_bad_inputs_give_clear_errors(tmp_path):
    from runtime import simulate
    from runtime.plan_io import PlanFileError, load_plan

    bad = tmp_path / "p.json"
    bad.write_text("{not json")
    with pytest.raises(PlanFileError, match=r"p.json:1:2: not JSON"):
        load_plan(bad)
    bad.write_text('{"format": "crf-plan/1", "uavs": {}, "uavs": []}')  # the last would win
    with pytest.raises(PlanFileError) as err:
        load_plan(bad)
    assert str(err.value) == (
        f'{bad}: not a plan: the document: the key "uavs" is given twice in one object '
        "(dict, then list)"
    )
    stray = plan_of(track("UAV7", "searcher", (0, 0), 10.0, []))
    with pytest.raises(ValueError, match=r"UAV7.*no pad"):
        simulate(stray, scene(), allow_invalid=True)


@pytest.mark.slow
def test_cli_simulate_verifies_a_mission_end_to_end(tmp_path):
    from knowledge_base.generator import generate_scene

    s = tmp_path / "scene.json"
    s.write_text(scene_to_json(generate_scene(7)))
    from importlib.resources import files

    mission = files("knowledge_base") / "data" / "exemplars" / "unified-sar.crf"
    out = tmp_path / "out"
    r = CliRunner().invoke(
        cli, ["simulate", str(mission), "--scene", str(s), "--out", str(out), "--format", "json"]
    )
    assert r.exit_code in (0, 1), r.output
    m = json.loads(r.stdout)
    assert m["verified"] and m["mapping_coverage"] >= 0.95
    assert (out / "trace.jsonl").exists() and (out / "links.png").exists()
