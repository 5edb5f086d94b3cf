"""`crf export` writes only what a record proves, inside its folder, as strict JSON; bad plan and
record files are one line and exit 1 in `export` and `simulate` (issue 20, items 1 and 5)."""

from __future__ import annotations

import dataclasses
import json

import pytest
from click.testing import CliRunner

from crf_compiler.cli import cli
from knowledge_base.kb import load_kb
from knowledge_base.scene import scene_to_json
from runtime.qgc_gate import ExportError, plan_file, safe_uav_id
from tests.support.runtime_plans import plan_of, scene, track


def _plan(sc):
    p = plan_of(
        track("UAV1", "inspector", (0, -25), 60.0, [(300, -25)]),
        track("UAV3", "relay", (0, 25), 70.0, [(150, 25)]),
    )
    return dataclasses.replace(p, hashes={"scene": sc.digest(), "kb": load_kb().digest()})


@pytest.fixture
def files(tmp_path):
    """(plan file, scene file, record file) for a plan proved on the test scene."""
    sc = scene()
    plan = _plan(sc)
    p, s, r = tmp_path / "plan.json", tmp_path / "scene.json", tmp_path / "record.json"
    p.write_text(plan.dumps())
    s.write_text(scene_to_json(sc))
    r.write_text(json.dumps({"verdict": "valid", "plan_hash": plan.digest()}))
    return p, s, r


def _export(p, s, r, out, *extra):
    args = ["export", str(p), "--scene", str(s), "--qgc", str(out), "--record", str(r), *extra]
    return CliRunner().invoke(cli, args)


def _refused(res, *words):
    assert res.exit_code == 1, res.output
    assert "Traceback" not in res.output, res.output
    # progress lines ("[  0.0 s] loading: ...") may come first; the refusal is one line
    errors = [ln for ln in res.output.splitlines() if ln.startswith("error:")]
    assert len(errors) == 1, res.output
    text = errors[0]
    for w in words:
        assert w in text, text


def _record_for(r, text):
    """A record naming exactly this text's hash: what a forger (or a careless script) writes."""
    from verifier.plan import sha256_text

    r.write_text(json.dumps({"verdict": "valid", "plan_hash": sha256_text(text)}))


def test_proved_plan_exports(files, tmp_path):
    res = _export(*files, tmp_path / "q")
    assert res.exit_code == 0, res.output
    for name in ("UAV1.plan", "UAV3.plan", "WARNINGS.txt"):
        assert (tmp_path / "q" / name).exists()


def test_uav_id_escaping_the_folder_is_refused(files, tmp_path):
    p, s, r = files
    doc = json.loads(p.read_text())
    doc["uavs"]["../../escaped"] = doc["uavs"].pop("UAV1")
    p.write_text(json.dumps(doc, indent=1) + "\n")
    _record_for(r, p.read_text())
    out = tmp_path / "a" / "b" / "q"
    _refused(_export(p, s, r, out), "uavs", "UAV id")
    assert not list(tmp_path.rglob("escaped.plan"))
    for bad in ("../x", "a.b", "C:x", "", "NUL", "x" * 65):
        with pytest.raises(ExportError):
            safe_uav_id(bad)
    assert plan_file(tmp_path, "UAV1") == (tmp_path / "UAV1.plan").resolve()


def test_edited_waypoint_is_refused(files, tmp_path):
    p, s, r = files
    doc = json.loads(p.read_text())
    doc["uavs"]["UAV1"]["waypoints"][5]["p"][0] += 40.0
    p.write_text(json.dumps(doc, indent=1) + "\n")
    _refused(_export(p, s, r, tmp_path / "q"), "record proves plan")
    assert not (tmp_path / "q").exists()


def test_edited_file_with_a_matching_record_but_not_canonical_is_refused(files, tmp_path):
    p, s, r = files
    doc = json.loads(p.read_text())
    doc["extra"] = "a field the verifier never saw"
    p.write_text(json.dumps(doc))
    _record_for(r, p.read_text())
    _refused(_export(p, s, r, tmp_path / "q"), "edited or re-written")


def test_time_running_backwards_is_refused(files, tmp_path):
    from verifier.plan import Plan

    p, s, r = files
    doc = json.loads(p.read_text())
    wps = doc["uavs"]["UAV1"]["waypoints"]
    wps[6]["t_s"] = wps[4]["t_s"]  # and a record forged for exactly that file
    text = Plan.from_json(doc).dumps()
    p.write_text(text)
    _record_for(r, text)
    _refused(_export(p, s, r, tmp_path / "q"), "waypoints[6].t_s", "backwards")


def test_nan_coordinates_are_refused(files, tmp_path):
    p, s, r = files
    text = p.read_text()
    doc = json.loads(text)
    old = json.dumps(doc["uavs"]["UAV1"]["waypoints"][3]["p"][0])
    p.write_text(text.replace(old, "NaN", 1))
    _record_for(r, p.read_text())
    _refused(_export(p, s, r, tmp_path / "q"), "NaN")
    doc["uavs"]["UAV1"]["waypoints"][3]["p"][0] = 1e400  # parses as inf in Python
    p.write_text(json.dumps(doc).replace("Infinity", "1e400"))
    _refused(_export(p, s, r, tmp_path / "q"), "finite number")
    assert not (tmp_path / "q").exists()


def test_written_files_are_strict_json(files, tmp_path):
    res = _export(*files, tmp_path / "q")
    assert res.exit_code == 0, res.output

    def refuse(name):
        raise AssertionError(f"{name} in a .plan file")

    for f in (tmp_path / "q").glob("*.plan"):
        json.loads(f.read_text(), parse_constant=refuse)


def test_plan_for_another_scene_is_refused(files, tmp_path):
    p, s, r = files
    other = tmp_path / "other.json"
    other.write_text(scene_to_json(scene(zone_center=(600, 100))))
    _refused(_export(p, other, r, tmp_path / "q"), "another scene")


def test_record_that_is_not_valid_is_refused(files, tmp_path):
    p, s, r = files
    rec = json.loads(r.read_text())
    r.write_text(json.dumps({**rec, "verdict": "unknown"}))
    _refused(_export(p, s, r, tmp_path / "q"), "'unknown'")


def test_confirmation_record_binds_the_scene(files, tmp_path):
    p, s, r = files
    digest = json.loads(r.read_text())["plan_hash"]
    r.write_text(json.dumps({"hashes": {"plan": digest, "scene": "sha256:" + "0" * 64}}))
    _refused(_export(p, s, r, tmp_path / "q"), "another scene")
    r.write_text(json.dumps({"hashes": {"plan": digest, "scene": scene().digest()}}))
    assert _export(p, s, r, tmp_path / "q").exit_code == 0


def test_export_without_a_proof_is_refused(files, tmp_path):
    p, s, _ = files
    res = CliRunner().invoke(cli, ["export", str(p), "--scene", str(s), "--qgc", str(tmp_path)])
    assert res.exit_code == 2 and "--record" in res.output and not list(tmp_path.glob("*.plan"))


# -- bad plan and record files (issue 20 item 5): one line, exit 1, the field named ---------


def _mutated(p, change):
    doc = json.loads(p.read_text())
    doc = change(doc)
    p.write_text(json.dumps(doc))


def _both_commands_refuse(files, tmp_path, *words):
    p, s, r = files
    _refused(_export(p, s, r, tmp_path / "q"), *words)
    res = CliRunner().invoke(
        cli, ["simulate", "--plan", str(p), "--scene", str(s), "--out", str(tmp_path / "o")]
    )
    _refused(res, *words)


def _set(path, value):
    def change(doc):
        node = doc
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
        return doc

    return change


def test_plan_that_is_a_json_list(files, tmp_path):
    _mutated(files[0], lambda d: [d])
    _both_commands_refuse(files, tmp_path, "plan: expected an object, got a list")


def test_uavs_as_a_list(files, tmp_path):
    _mutated(files[0], lambda d: {**d, "uavs": list(d["uavs"].values())})
    _both_commands_refuse(files, tmp_path, "uavs: expected an object, got a list")


def test_waypoints_as_a_dict(files, tmp_path):
    _mutated(files[0], _set(["uavs", "UAV1", "waypoints"], {"0": 1}))
    _both_commands_refuse(files, tmp_path, "uavs.UAV1.waypoints: expected a list")


def test_waypoint_that_is_a_number(files, tmp_path):
    _mutated(files[0], _set(["uavs", "UAV1", "waypoints", 3], 7))
    _both_commands_refuse(files, tmp_path, "uavs.UAV1.waypoints[3]: expected an object, got 7")


def test_tasks_as_a_list(files, tmp_path):
    _mutated(files[0], _set(["tasks"], [1, 2]))
    _both_commands_refuse(files, tmp_path, "tasks: expected an object, got a list")


def test_waypoint_time_that_is_a_string(files, tmp_path):
    _mutated(files[0], _set(["uavs", "UAV1", "waypoints", 3, "t_s"], "x"))
    _both_commands_refuse(files, tmp_path, 'uavs.UAV1.waypoints[3].t_s: expected a number, got "x"')


def test_binary_and_huge_number_plan_files(files, tmp_path):
    p = files[0]
    p.write_bytes(b"\xff\xfe\x00binary")
    _both_commands_refuse(files, tmp_path, "not UTF-8")
    p.write_text('{"format": "crf-plan/1", "mission": ' + "9" * 5000 + "}")
    _both_commands_refuse(files, tmp_path, "not a plan")
    p.write_text("[" * 100_000 + "]" * 100_000)
    _both_commands_refuse(files, tmp_path, "not a plan")


def test_record_that_is_a_json_list(files, tmp_path):
    p, s, r = files
    r.write_text("[1, 2]")
    _refused(_export(p, s, r, tmp_path / "q"), "record: expected an object, got list")
    res = CliRunner().invoke(
        cli,
        ["simulate", "--plan", str(p), "--record", str(r), "--scene", str(s), "--out", str(tmp_path / "o")],
    )  # fmt: skip
    _refused(res, "record: expected an object")
    r.write_text(json.dumps({"verdict": 3, "plan_hash": "x"}))
    _refused(_export(p, s, r, tmp_path / "q"), "verdict: expected a string")
