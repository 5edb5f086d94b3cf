"""Issue 20, item 5: bad scene and KB files give one clear error, never a traceback.

One test per finding, through the real CLI and through the loaders, then a hypothesis fuzz
of mutated real files (bounded in the default run, longer under `-m slow`)."""

from __future__ import annotations

import json
import shutil
import tempfile
from pathlib import Path

import pytest
import yaml
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings

from crf_compiler.cli import cli
from knowledge_base import KBError, SceneError, load_kb, load_scene, scene_from_dict
from knowledge_base.generator import generate_scene
from knowledge_base.kb import builtin_kb_dir
from knowledge_base.scene import scene_to_json
from tests.knowledge_base.mutations import assert_places, mutated_json, mutated_kb
from tests.support.paths import EXAMPLES

GOOD = scene_to_json(generate_scene(7))
BINARY = b"\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR" + bytes(range(256))


@pytest.fixture()
def runner():
    return CliRunner()


def _scene(tmp_path: Path, text: str | bytes, name: str = "s.json") -> Path:
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8"))
    return path


def _ceiling(value: str) -> str:
    """The good scene with area.ceiling_m written as `value`."""
    assert '"ceiling_m": 120' in GOOD
    return GOOD.replace('"ceiling_m": 120', f'"ceiling_m": {value}')


def _scene_errors(runner, args: list[str]) -> list[str]:
    result = runner.invoke(cli, args)
    assert result.exit_code == 1, result.output
    assert result.exception is None or isinstance(result.exception, SystemExit), result.output
    assert "Traceback" not in result.output
    return [line for line in result.output.splitlines() if line.startswith("error: ")]


def _only_error(runner, args: list[str]) -> str:
    errors = _scene_errors(runner, args)
    assert len(errors) == 1, errors
    return errors[0]


# --- scene files ---


@pytest.mark.parametrize(
    "command",
    [
        ["scene", "check", "{s}"],
        ["scene", "show", "{s}", "-o", "{d}/x.png"],
        ["check", "{m}", "--scene", "{s}"],
        ["compile", "{m}", "--scene", "{s}", "-o", "{d}/p.json"],
    ],
)
def test_binary_scene_is_one_error_not_attribute_error(runner, tmp_path, command):
    scene = _scene(tmp_path, BINARY)
    mission = str(EXAMPLES / "sector-search.crf")
    args = [a.format(s=scene, d=tmp_path, m=mission) for a in command]
    line = _only_error(runner, args)
    assert line == f"error: {scene}: line 1 column 1: not UTF-8 text (byte 0x89)"
    assert not (tmp_path / "p.json").exists()


def test_binary_byte_after_text_names_its_line_and_column(tmp_path):
    scene = _scene(tmp_path, b'{\n  "format": "crf-\xffscene/1"\n}')
    with pytest.raises(SceneError) as err:
        load_scene(scene)
    assert err.value.problems == ["line 2 column 18: not UTF-8 text (byte 0xff)"]


def test_scene_number_1e400_is_not_finite(runner, tmp_path):
    scene = _scene(tmp_path, _ceiling("1e400"))
    assert _only_error(runner, ["scene", "check", str(scene)]) == (
        f"error: {scene}: area.ceiling_m: not a finite number (too large, NaN or Infinity)"
    )


def test_scene_nan_and_infinity_literals_are_not_finite(tmp_path):
    for literal in ("NaN", "-Infinity"):
        with pytest.raises(SceneError) as err:
            load_scene(_scene(tmp_path, _ceiling(literal)))
        assert err.value.problems == [
            "area.ceiling_m: not a finite number (too large, NaN or Infinity)"
        ]


def test_scene_5000_digit_integer_is_out_of_range(runner, tmp_path):
    scene = _scene(tmp_path, _ceiling("9" * 5000))
    assert _only_error(runner, ["scene", "check", str(scene)]) == (
        f"error: {scene}: area.ceiling_m: an integer of 5000 digits is out of range"
    )


def test_scene_100000_deep_nesting_names_line_and_column(runner, tmp_path):
    scene = _scene(tmp_path, _ceiling("[" * 100_000 + "]" * 100_000))
    line = _only_error(runner, ["scene", "show", str(scene), "-o", str(tmp_path / "x.png")])
    # the 65th level, counting the document's and the area's braces
    column = GOOD.splitlines()[12].index("120") + 1 + 62
    assert line == f"error: {scene}: line 13 column {column}: nested deeper than 64 levels"


def test_scene_nesting_below_the_parser_limit_names_the_field(tmp_path):
    with pytest.raises(SceneError) as err:
        load_scene(_scene(tmp_path, _ceiling("[" * 200 + "]" * 200)))
    (problem,) = err.value.problems
    assert problem.startswith("area.ceiling_m[0][0]") and "nested deeper than 64 levels" in problem


def test_scene_area_of_1e308_is_out_of_range(runner, tmp_path):
    text = GOOD.replace('"min": [-1000, -1000]', '"min": [-1e308, -1000]')
    text = text.replace('"max": [1000, 1000]', '"max": [1e308, 1000]')
    scene = _scene(tmp_path, text)
    assert _scene_errors(runner, ["scene", "show", str(scene), "-o", str(tmp_path / "x.png")]) == [
        f"error: {scene}: area.min[0]: -1e+308 is out of range (at most 1,000,000 in size)",
        f"error: {scene}: area.max[0]: 1e+308 is out of range (at most 1,000,000 in size)",
    ]


def test_scene_larger_than_16_mib_is_refused(tmp_path):
    scene = _scene(tmp_path, GOOD + " " * (16 * 1024 * 1024))
    with pytest.raises(SceneError) as err:
        load_scene(scene)
    assert err.value.problems == ["the file is larger than the 16 MiB limit"]


def test_scene_from_dev_zero_is_bounded():
    with pytest.raises(SceneError) as err:
        load_scene("/dev/zero")
    assert err.value.problems == ["the file is larger than the 16 MiB limit"]


def test_scene_with_more_than_1000_obstacles_is_refused(tmp_path):
    data = json.loads(GOOD)
    data["obstacles"] = [data["obstacles"][0]] * 1001
    with pytest.raises(SceneError) as err:
        scene_from_dict(data, "many.json")
    assert "obstacles: at most 1,000 entries, got 1,001" in err.value.problems


def test_scene_obstacle_kind_as_a_list_is_a_field_error():
    data = json.loads(GOOD)
    data["obstacles"][0]["kind"] = ["box"]
    with pytest.raises(SceneError) as err:
        scene_from_dict(data)
    assert err.value.problems == [
        'obstacles[0].kind: expected one of box, cylinder, wall, got ["box"]'
    ]


def test_valid_scene_loads_to_the_same_bytes(tmp_path):
    for seed in (1, 7, 42):
        text = scene_to_json(generate_scene(seed))
        assert scene_to_json(load_scene(_scene(tmp_path, text))) == text


# --- knowledge-base files ---


def _kb_copy(tmp_path: Path) -> Path:
    kb_dir = tmp_path / "kb"
    shutil.copytree(builtin_kb_dir(), kb_dir)
    return kb_dir


def _edit(path: Path, old: str, new: str) -> None:
    text = path.read_text(encoding="utf-8")
    assert old in text
    path.write_text(text.replace(old, new, 1), encoding="utf-8")


def _kb_errors(runner, tmp_path: Path, kb_dir: Path) -> list[str]:
    scene = _scene(tmp_path, GOOD)
    return _scene_errors(runner, ["scene", "check", str(scene), "--kb", str(kb_dir)])


def test_binary_kb_file_is_one_error(runner, tmp_path):
    kb_dir = _kb_copy(tmp_path)
    (kb_dir / "limits.yaml").write_bytes(BINARY)
    assert _kb_errors(runner, tmp_path, kb_dir) == [
        f"error: {kb_dir}/limits.yaml: line 1 column 1: not UTF-8 text (byte 0x89)"
    ]


def test_kb_quantity_1e400_is_out_of_range(runner, tmp_path):
    kb_dir = _kb_copy(tmp_path)
    _edit(kb_dir / "limits.yaml", "cruise_speed: 9.5 m/s", "cruise_speed: 1e400 m/s")
    assert _kb_errors(runner, tmp_path, kb_dir) == [
        f"error: {kb_dir}/limits.yaml: cruise_speed: '1e400 m/s' is out of range "
        "(at most 1,000,000 in SI units)"
    ]


def test_kb_yaml_float_infinity_is_not_finite(tmp_path):
    kb_dir = _kb_copy(tmp_path)
    _edit(kb_dir / "limits.yaml", "detection_threshold: 0.5", "detection_threshold: .inf")
    with pytest.raises(KBError) as err:
        load_kb(kb_dir)
    assert err.value.problems == [
        "limits.yaml: sensors.infrared.detection_threshold: "
        "not a finite number (too large, NaN or Infinity)"
    ]


def test_kb_5000_digit_integer_is_out_of_range(runner, tmp_path):
    kb_dir = _kb_copy(tmp_path)
    _edit(kb_dir / "rules.yaml", "- id: 1\n", f"- id: {'7' * 5000}\n")
    assert _kb_errors(runner, tmp_path, kb_dir) == [
        f"error: {kb_dir}/rules.yaml: [0].id: an integer of 5000 digits is out of range"
    ]


def test_kb_100000_deep_nesting_names_line_and_column(runner, tmp_path):
    kb_dir = _kb_copy(tmp_path)
    (kb_dir / "objectives.yaml").write_text("[" * 100_000 + "]" * 100_000)
    assert _kb_errors(runner, tmp_path, kb_dir) == [
        f"error: {kb_dir}/objectives.yaml: line 1 column 65: nested deeper than 64 levels"
    ]


def test_kb_alias_bomb_is_refused(tmp_path):
    kb_dir = _kb_copy(tmp_path)
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [{', '.join([f'*a{i - 1}'] * 10)}]" for i in range(1, 12)]
    (kb_dir / "fleet.yaml").write_text("\n".join(lines) + "\n")
    with pytest.raises(KBError) as err:
        load_kb(kb_dir)
    assert (
        err.value.problems[0]
        == "fleet.yaml: a1[0]: a YAML alias is not allowed (write the value out)"
    )


def test_kb_bare_date_and_impossible_date(tmp_path):
    kb_dir = _kb_copy(tmp_path)
    _edit(kb_dir / "limits.yaml", "cruise_speed: 9.5 m/s", "cruise_speed: 2024-01-02")
    with pytest.raises(KBError) as err:
        load_kb(kb_dir)
    assert err.value.problems == [
        "limits.yaml: cruise_speed: expected text, a number, true/false, a list or a mapping, "
        "got a date (quote it to make it text)"
    ]
    _edit(kb_dir / "limits.yaml", "cruise_speed: 2024-01-02", "cruise_speed: 2024-13-45")
    with pytest.raises(KBError) as err:
        load_kb(kb_dir)
    assert err.value.problems == [
        "limits.yaml: line 2 column 15: not valid YAML: month must be in 1..12"
    ]


def test_kb_non_text_key_is_refused(tmp_path):
    kb_dir = _kb_copy(tmp_path)
    _edit(kb_dir / "fleet.yaml", "UAV1:", "1:")
    with pytest.raises(KBError) as err:
        load_kb(kb_dir)
    assert err.value.problems == ["fleet.yaml: the document: the key 1 must be text (quote it)"]


def test_kb_infrared_sensor_as_text_is_a_field_error(tmp_path):
    kb_dir = _kb_copy(tmp_path)
    text = (kb_dir / "limits.yaml").read_text()
    start = text.index("  infrared:")
    end = text.index("lane_overlap:")
    (kb_dir / "limits.yaml").write_text(text[:start] + "  infrared: maps\n" + text[end:])
    with pytest.raises(KBError) as err:
        load_kb(kb_dir)
    assert err.value.problems == ['limits.yaml: sensors.infrared: expected an object, got "maps"']


def test_kb_field_of_view_message_gives_the_bound_it_enforces(tmp_path):
    # it said "between 0 and 180 deg" while refusing 179 deg (the bound is 3.1 rad)
    kb_dir = _kb_copy(tmp_path)
    _edit(kb_dir / "limits.yaml", "field_of_view: 90 deg", "field_of_view: 179 deg")
    with pytest.raises(KBError) as err:
        load_kb(kb_dir)
    assert err.value.problems == [
        "limits.yaml: sensors.scene.field_of_view: must be more than 0 and less than 177.6 deg, "
        'got "179 deg"'
    ]


def test_kb_file_larger_than_1_mib_is_refused(tmp_path):
    kb_dir = _kb_copy(tmp_path)
    with (kb_dir / "tactics.yaml").open("a") as f:
        f.write("#" * (1024 * 1024))
    with pytest.raises(KBError) as err:
        load_kb(kb_dir)
    assert err.value.problems == ["tactics.yaml: the file is larger than the 1 MiB limit"]


def test_builtin_kb_digest_is_unchanged_by_the_plain_data_loader():
    # the reference: what plain yaml.safe_load makes of the same files
    root = builtin_kb_dir()
    names = ("fleet.yaml", "limits.yaml", "rules.yaml", "objectives.yaml", "tactics.yaml")
    raw = {n: yaml.safe_load((root / n).read_text(encoding="utf-8")) for n in names}
    index = "exemplars/index.yaml"
    raw[index] = yaml.safe_load((root / "exemplars" / "index.yaml").read_text(encoding="utf-8"))
    for item in raw[index]:
        raw[f"exemplars/{item['program']}"] = (root / "exemplars" / item["program"]).read_text(
            encoding="utf-8"
        )
    canonical = json.dumps(raw, sort_keys=True, separators=(",", ":"), ensure_ascii=False)
    assert load_kb().canonical == canonical


# --- fuzz: mutated real files ---


def _fuzz_scene(blob: bytes) -> None:
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "s.json"
        path.write_bytes(blob)
        try:
            load_scene(path, fleet_ids=("UAV1", "UAV2", "UAV3"))
        except SceneError as exc:
            assert_places(exc.problems)


def _fuzz(examples: int) -> settings:
    return settings(
        max_examples=examples, deadline=None, suppress_health_check=[HealthCheck.too_slow]
    )


@_fuzz(150)
@given(mutated_json(GOOD))
def test_fuzz_scene_files(blob):
    _fuzz_scene(blob)


@pytest.mark.slow
@_fuzz(5000)
@given(mutated_json(GOOD))
def test_fuzz_scene_files_long(blob):
    _fuzz_scene(blob)


def _fuzz_kb(name: str, blob: bytes) -> None:
    with tempfile.TemporaryDirectory() as d:
        kb_dir = Path(d) / "kb"
        shutil.copytree(builtin_kb_dir(), kb_dir)
        (kb_dir / name).write_bytes(blob)
        try:
            load_kb(kb_dir)
        except KBError as exc:
            for p in exc.problems:
                assert p.startswith(f"{name}: ") or p.startswith("exemplars/"), p
            assert_places([p.split(": ", 1)[1] for p in exc.problems if p.startswith(name)])


@_fuzz(100)
@given(mutated_kb())
def test_fuzz_kb_files(case):
    _fuzz_kb(*case)


@pytest.mark.slow
@_fuzz(3000)
@given(mutated_kb())
def test_fuzz_kb_files_long(case):
    _fuzz_kb(*case)


def test_a_scene_key_given_twice_is_an_error_not_the_last_value(runner, tmp_path):
    # json.loads kept the last "name" and dropped the first without a word
    text = GOOD.replace('"name": "scene-0007",', '"name": "scene-0007", "name": "other",', 1)
    assert text != GOOD
    error = _only_error(runner, ["scene", "check", str(_scene(tmp_path, text))])
    assert error.endswith(
        'the document: the key "name" is given twice in one object ("scene-0007", then "other")'
    )


def test_a_kb_key_given_twice_names_both_lines(tmp_path):
    # yaml.safe_load kept the last cruise_speed (5 m/s, appended at the end) without a word
    kb_dir = _kb_copy(tmp_path)
    limits = kb_dir / "limits.yaml"
    first = next(
        n
        for n, ln in enumerate(limits.read_text().splitlines(), 1)
        if ln.startswith("cruise_speed")
    )
    limits.write_text(limits.read_text() + "cruise_speed: 5 m/s\n")
    last = len(limits.read_text().splitlines())
    with pytest.raises(KBError) as err:
        load_kb(kb_dir)
    assert err.value.problems == [
        f"limits.yaml: line {last} column 1: not valid YAML: the key 'cruise_speed' is given "
        f"twice (first at line {first})"
    ]
