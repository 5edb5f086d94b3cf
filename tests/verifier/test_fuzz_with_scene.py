"""Fuzzing the verifier with a scene, and plan files (issue 20): grammar-drawn programs and real
missions mutated line by line, verified on generated scenes; compiled plans mutated as JSON and
read by `load_plan`, `crf simulate --plan` and `crf export`.

Every mission gives a verification, never an exception: each diagnostic has a known code and a
span inside the text, the JSON form is strict, the verdict is valid, invalid or unknown, and a
valid verdict carries its plan. Every plan file gives a plan or one error line, never a
traceback, and `export` writes only inside its folder. The default run is bounded (a few dozen
examples); `-m slow` runs the long sweep, where any one input taking more than 60 s fails with
that input (the verifier must stop at its count bounds with CRF-U901 or CRF-E103 long before)."""

from __future__ import annotations

import contextlib
import copy
import json
import math
import os
import re
import signal
import tempfile
import time
from pathlib import Path

import lark
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.lark import from_lark

from crf_compiler.cli import cli
from dsl.codes import CODES
from knowledge_base.generator import generate_scene
from knowledge_base.kb import load_kb
from knowledge_base.scene import scene_to_json
from runtime.plan_io import PlanFileError, load_plan
from tests.support.paths import DATA, EXAMPLES
from verifier import verify

# -- seeds: the real missions; the slow ones (several seconds each) only in the long run ------

_SLOW_SEEDS = {"avoid-northwest.crf", "plan-pipelined-too-far-apart.crf", "plan-e202-w601-w604.crf"}
_ALL = sorted(EXAMPLES.glob("*.crf")) + sorted((DATA / "missions").glob("*.crf"))
SEEDS = [p.read_text() for p in _ALL]
QUICK_SEEDS = [p.read_text() for p in _ALL if p.name not in _SLOW_SEEDS]
SCENE_SEEDS = (1, 7, 23)
_SCENES: dict = {}


def scene_of(seed: int):
    if seed not in _SCENES:
        _SCENES[seed] = generate_scene(seed)
    return _SCENES[seed]


QUICK = settings(max_examples=30, deadline=None, suppress_health_check=list(HealthCheck))
LONG = settings(max_examples=1_000, deadline=None, suppress_health_check=list(HealthCheck))
HANG_S = 60  # the long run's wall-clock guard per input

# Numbers as the mission language writes them (no exponent): zero, tiny, huge, 2**32, negative,
# and 309 digits (infinity as a float).
EXTREME = ["0", "0.0000001", "1000000000", "4294967296", "-5", "-0.5", "9" * 309, "0.000", "1"]
_NUMBER = re.compile(r"(?<![\w.])\d+(?:\.\d+)?")
_REGIONS = re.compile(
    r"\b(zone|area|unmapped|wind_zones|sector [A-Z]{1,2}|object \"[^\"\n]*\")(?=[\s,)])"
)
_TASK = re.compile(r"^task (\w+)", re.M)


# -- grammar-drawn programs: the generation grammar (plausible programs), with wild numbers ----

_GEN = lark.Lark(
    (Path(__file__).resolve().parents[2] / "dsl" / "grammar" / "mission_gen.lark").read_text(),
    parser="earley",
    lexer="dynamic",
)
_wild = st.sampled_from(EXTREME[:5] + ["2000", "0.01", "100000"])
_alt = st.one_of(st.from_regex(r"(0|[1-9][0-9]{0,3})(\.[0-9]{1,2})?", fullmatch=True), _wild)
_GEN_TERMINALS = {
    "UAV": st.sampled_from(["UAV1", "UAV2", "UAV3", "UAV4", "UAV9"]),
    "ALT": _alt,
    "COORD": st.one_of(_alt, _alt.map(lambda s: "-" + s if not s.startswith("-") else s)),
    "COUNT": st.one_of(st.sampled_from("123456789"), st.sampled_from(["2000", "4294967296"])),
    "TASK": st.sampled_from(["mapping", "searching", "relaying", "inspect", "homing", "map_a"]),
}
programs = from_lark(_GEN, explicit=_GEN_TERMINALS)


# -- mutated programs: the real missions with line-level edits ----------------------------------


def _swap_regions(text: str, draw) -> str:
    found = list(_REGIONS.finditer(text))
    if len(found) < 2:
        return text
    i, j = sorted(draw(st.lists(st.sampled_from(range(len(found))), min_size=2, max_size=2)))
    a, b = found[i], found[j]
    return text[: a.start()] + b.group(0) + text[a.end() : b.start()] + a.group(0) + text[b.end() :]


def _reorder_constraints(text: str, draw) -> str:
    m = re.search(r"constraints \{\n(.*?)\n\}", text, re.S)
    if not m:
        return text
    lines = m.group(1).split("\n")
    order = draw(st.permutations(lines))
    return text[: m.start(1)] + "\n".join(order) + text[m.end(1) :]


def _duplicate_task_name(text: str, draw) -> str:
    names = _TASK.findall(text)
    if len(names) < 2:
        return text
    src, dst = draw(st.sampled_from(names)), draw(st.sampled_from(names))
    return re.sub(rf"^task {dst}\b", f"task {src}", text, count=1, flags=re.M)


def _extreme_number(text: str, draw) -> str:
    found = list(_NUMBER.finditer(text))
    if not found:
        return text
    m = draw(st.sampled_from(found))
    return text[: m.start()] + draw(st.sampled_from(EXTREME)) + text[m.end() :]


@st.composite
def mutated(draw, seeds=SEEDS) -> str:
    text = draw(st.sampled_from(seeds))
    for _ in range(draw(st.integers(1, 4))):
        kind = draw(st.sampled_from(["number", "number", "line", "constraints", "task", "region"]))
        if kind == "number":
            text = _extreme_number(text, draw)
        elif kind == "line":
            lines = text.split("\n")
            i = draw(st.integers(0, len(lines) - 1))
            if draw(st.booleans()):
                del lines[i]
            else:
                lines[i:i] = [lines[i]] * draw(st.sampled_from([1, 1, 2, 30]))
            text = "\n".join(lines)
        elif kind == "constraints":
            text = _reorder_constraints(text, draw)
        elif kind == "task":
            text = _duplicate_task_name(text, draw)
        else:
            text = _swap_regions(text, draw)
    return text


# -- the properties: verification ---------------------------------------------------------------


class Hang(AssertionError):
    pass


@contextlib.contextmanager
def wall_clock_guard(seconds: int | None, what: str):
    """Fail with the input when one example runs past `seconds` (the long run only)."""
    if not seconds:
        yield
        return

    def _alarm(signum, frame):
        raise Hang(f"ran past {seconds} s (no count bound stopped it):\n{what}")

    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def _assert_span_inside(d, text: str) -> None:
    s = d.span
    assert s is not None, d
    lines = text.removeprefix("\ufeff").split("\n")
    assert 1 <= s.line <= s.end_line <= len(lines), (d, len(lines))
    assert s.column >= 1 and (s.end_line, s.end_column) > (s.line, s.column), d
    assert s.column <= len(lines[s.line - 1]) + 1, d
    assert s.end_column <= len(lines[s.end_line - 1]) + 2, d  # at most just past the line


def check_verification(text: str, scene, kb) -> None:
    v = verify(text, "fuzz.crf", scene, kb)
    assert v.verdict in ("valid", "invalid", "unknown"), v.verdict
    if v.verdict == "valid":
        assert v.plan is not None
    for d in v.diagnostics:
        assert d.code in CODES, d
        _assert_span_inside(d, text)
    json.dumps(v.to_json(), allow_nan=False)


def _log(what: str, t0: float) -> None:
    """One line per input to $CRF_FUZZ_LOG, when set: the long run's tally even if it is cut."""
    if os.environ.get("CRF_FUZZ_LOG"):
        with open(os.environ["CRF_FUZZ_LOG"], "a") as fh:
            fh.write(f"{what} {time.perf_counter() - t0:.3f}\n")


def _run(text: str, scene_seed: int, kb, guard: int | None) -> None:
    t0 = time.perf_counter()
    with wall_clock_guard(guard, f"scene seed {scene_seed}, mission:\n{text}"):
        check_verification(text, scene_of(scene_seed), kb)
    _log("verify", t0)


_scene_seeds = st.sampled_from(SCENE_SEEDS)


@QUICK
@given(text=programs, seed=_scene_seeds)
def test_fuzz_grammar_programs_with_scene(kb, text: str, seed: int) -> None:
    _run(text, seed, kb, None)


@settings(QUICK, max_examples=40)
@given(text=mutated(QUICK_SEEDS), seed=_scene_seeds)
def test_fuzz_mutated_missions_with_scene(kb, text: str, seed: int) -> None:
    _run(text, seed, kb, None)


@pytest.mark.slow
@LONG
@given(text=programs, seed=_scene_seeds)
def test_fuzz_grammar_programs_with_scene_long(kb, text: str, seed: int) -> None:
    _run(text, seed, kb, HANG_S)


@pytest.mark.slow
@LONG
@given(text=mutated(), seed=_scene_seeds)
def test_fuzz_mutated_missions_with_scene_long(kb, text: str, seed: int) -> None:
    _run(text, seed, kb, HANG_S)


# -- plan files ----------------------------------------------------------------------------------

_PLAN_SCENE = 7


def _base():
    """A real compiled plan (building-inspection on scene 7) and its `crf check` record."""
    if "base" not in _SCENES:
        text = (EXAMPLES / "building-inspection.crf").read_text()
        v = verify(text, "building-inspection.crf", scene_of(_PLAN_SCENE), load_kb())
        assert v.verdict == "valid"
        _SCENES["base"] = (v.plan.to_json(), v.to_json(), v.plan.digest())
    return _SCENES["base"]


_ODD_VALUES = [
    0,
    1e-7,
    1e9,
    4294967296,
    -1,
    -1e308,
    1e308,
    math.nan,
    math.inf,
    -math.inf,
    True,
    None,
    "",
    "NaN",
    "../../escaped",
    "UAV1",
    [],
    [1, 2],
    [math.nan, 0, 0],
    {},
    {"t_s": 0},
    int("9" * 400),
]


_ODD_NUMBERS = [0, 1e-7, 1e9, 4294967296, -1, -1e308, 1e308, math.nan, math.inf, 3.5, -0.0]


def _at(doc, path):
    for k in path:
        doc = doc[k]
    return doc


def _paths(node, path=()):
    yield path
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _paths(v, (*path, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _paths(v, (*path, i))


@st.composite
def mutated_plan(draw, doc) -> str:
    """The plan's JSON with values swapped for other types or extremes, keys deleted or renamed,
    lists duplicated or reversed; NaN and Infinity written as JSON does not allow."""
    doc = json.loads(json.dumps(doc))
    for _ in range(draw(st.integers(1, 4))):
        paths = [p for p in _paths(doc) if p]
        path = draw(st.sampled_from(paths))
        parent = doc
        for k in path[:-1]:
            parent = parent[k]
        key = path[-1]
        kinds = ["number"] * 6 + ["value"] * 3 + ["delete", "rename", "list"] * 2 + ["root"]
        kind = draw(st.sampled_from(kinds))
        numbers = [p for p in paths if type(_at(doc, p)) in (int, float)]  # not bool
        if kind == "number" and numbers:  # a plan that still loads, with a value no flight has
            path = draw(st.sampled_from(numbers))
            parent, key = _at(doc, path[:-1]), path[-1]
            parent[key] = draw(st.sampled_from(_ODD_NUMBERS))
        elif kind == "value":  # a copy: a later step may mutate it (the shared list or dict
            # changed between examples, and hypothesis saw a flaky strategy)
            parent[key] = copy.deepcopy(draw(st.sampled_from(_ODD_VALUES)))
        elif kind == "delete":
            del parent[key]
        elif kind == "rename" and isinstance(parent, dict):
            parent[draw(st.sampled_from(["../../escaped", "", "UAV1", "a/b", "\u00e9", "0"]))] = (
                parent.pop(key)
            )
        elif kind == "list" and isinstance(parent[key], list) and parent[key]:
            parent[key] = draw(
                st.sampled_from([parent[key][::-1], parent[key] * 2, parent[key][:1]])
            )
        elif kind == "root":
            doc = draw(st.sampled_from([[doc], doc.get("uavs"), 7, None, "plan"]))
            if not isinstance(doc, dict):
                break
    text = json.dumps(doc, indent=1)
    if draw(st.integers(0, 9)) == 0:  # cut short
        text = text[: draw(st.integers(0, len(text)))]
    return text


def _plans():
    return st.deferred(lambda: mutated_plan(_base()[0]))


def check_load_plan(text: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / "plan.json"
        p.write_text(text)
        try:
            plan = load_plan(p)
        except PlanFileError as exc:
            assert "\n" not in str(exc), str(exc)
            return
        json.loads(plan.dumps(), parse_constant=_not_strict)


def _not_strict(constant: str):
    raise AssertionError(f"{constant} in a written plan")


_runner = CliRunner()


def _one_error_line(res) -> None:
    assert isinstance(res.exception, SystemExit | None), repr(res.exception)
    assert "Traceback" not in res.output, res.output
    assert res.exit_code in (1, 2), res.output
    errors = [ln for ln in res.output.splitlines() if ln.startswith("error")]
    assert len(errors) == 1, res.output


def check_commands(text: str, record: dict | None) -> None:
    """`simulate --plan` (without a proof: always refused before flight) and `export` (with the
    real plan's record, or a forger's naming exactly this file): one error line, or files only
    inside --qgc, each strict JSON."""
    from verifier.plan import sha256_text

    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        work = root / "a" / "b"
        work.mkdir(parents=True)
        p, s, r = work / "plan.json", work / "scene.json", work / "record.json"
        p.write_text(text)
        s.write_text(scene_to_json(scene_of(_PLAN_SCENE)))
        proof = record or {"verdict": "valid", "plan_hash": sha256_text(text)}
        r.write_text(json.dumps(proof))
        res = _runner.invoke(
            cli, ["simulate", "-q", "--plan", str(p), "--scene", str(s), "--out", str(work / "o")]
        )
        _one_error_line(res)
        qgc = work / "qgc"
        res = _runner.invoke(
            cli, ["export", str(p), "--scene", str(s), "--qgc", str(qgc), "--record", str(r)]
        )
        assert isinstance(res.exception, SystemExit | None), repr(res.exception)
        if res.exit_code != 0:
            _one_error_line(res)
        expected = {p, s, r, work / "o", qgc}
        for f in root.rglob("*"):
            if f.is_file() and f not in expected:
                assert qgc in f.parents or (work / "o") in f.parents, f"wrote {f}"
                if f.suffix == ".plan":
                    json.loads(f.read_text(), parse_constant=_not_strict)


@settings(QUICK, max_examples=150)
@given(_plans())
def test_fuzz_plan_files_load(text: str) -> None:
    check_load_plan(text)


@settings(QUICK, max_examples=30)
@given(text=_plans(), genuine=st.booleans())
def test_fuzz_plan_files_simulate_and_export(text: str, genuine: bool) -> None:
    check_commands(text, _base()[1] if genuine else None)


@pytest.mark.slow
@settings(LONG, max_examples=10_000)
@given(_plans())
def test_fuzz_plan_files_load_long(text: str) -> None:
    t0 = time.perf_counter()
    check_load_plan(text)
    _log("load_plan", t0)


@pytest.mark.slow
@settings(LONG, max_examples=2_000)
@given(text=_plans(), genuine=st.booleans())
def test_fuzz_plan_files_simulate_and_export_long(text: str, genuine: bool) -> None:
    t0 = time.perf_counter()
    with wall_clock_guard(HANG_S, text):
        check_commands(text, _base()[1] if genuine else None)
    _log("commands", t0)


# -- findings ------------------------------------------------------------------------------------


def test_hold_of_1e9_s_under_a_relay_is_answered_not_7_gb_of_relay_knots(kb):
    """Found by the mutated-mission fuzz: `hold 1000000000 s` by a relayed UAV made the relay
    synthesis enumerate a knot every few seconds of a 10^9 s window (7 GB, no end)."""
    text = (EXAMPLES / "building-inspection.crf").read_text()
    text = text.replace("  goto center", "  hold 1000000000 s\n  goto center")
    t0 = time.perf_counter()
    v = verify(text, "hold.crf", scene_of(7), kb)
    assert time.perf_counter() - t0 < 30
    assert v.verdict == "invalid"
    codes = {d.code for d in v.diagnostics}
    assert "CRF-E203" in codes and "CRF-U901" in codes
