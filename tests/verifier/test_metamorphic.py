"""Metamorphic properties of the verifier (issue 14), over example missions and generated scenes.

- A constraint the lowering does not plan around (a duplicate, a looser duplicate, a restated
  knowledge-base rule, a separation, a deadline) leaves the plan unchanged and can only turn
  valid into invalid, never the reverse; a plan still valid after it keeps every rule of the
  program before the addition (the independent referee, tests/verifier/referee.py).
- Permuting the constraints block never changes the plan.
- A stricter duplicate changes the verdict exactly as the stricter rule alone does.

Added constraints go at the end of the last constraint's line (newlines carry no meaning), so no
action moves to another line; the plan compared is the plan less the program's own hash (the
text changed, the flight must not). The default suite draws a few examples; `-m slow` 200 each.
"""

from __future__ import annotations

import hashlib
import json
from functools import lru_cache

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from knowledge_base.generator import generate_scene
from knowledge_base.kb import load_kb
from tests.support.paths import EXAMPLES
from tests.verifier.referee import referee
from verifier import verify

MISSIONS = ("building-inspection.crf", "patterns-and-rules.crf")
SEEDS = (0, 4, 12)
SLOW_SEEDS = tuple(range(20))
QUICK = settings(max_examples=3, deadline=None, suppress_health_check=list(HealthCheck),
                 derandomize=True)  # fmt: skip
SLOW = settings(max_examples=200, deadline=None, suppress_health_check=list(HealthCheck))
KB = load_kb()


def flight_digest(plan) -> str:
    """The plan's hash without the program's text hash."""
    d = plan.to_json()
    d.get("hashes", {}).pop("program", None)
    return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()


@lru_cache(maxsize=256)
def _verify(text: str, seed: int):
    return verify(text, "m.crf", generate_scene(seed), KB)


def _block(text: str) -> tuple[list[str], int, int]:
    """The program's lines and the indices of the constraints block's lines (first, last)."""
    lines = text.split("\n")
    start = next(i for i, line in enumerate(lines) if line.startswith("constraints {"))
    end = next(i for i in range(start, len(lines)) if lines[i].strip() == "}")
    return lines, start + 1, end - 1


def add_inline(text: str, constraint: str) -> str:
    """`constraint` appended to the last constraint line that has no comment."""
    lines, lo, hi = _block(text)
    k = max(i for i in range(lo, hi + 1) if lines[i].strip() and "#" not in lines[i])
    lines[k] = f"{lines[k]} {constraint}"
    return "\n".join(lines)


def permuted(text: str, order: list[int]) -> str:
    lines, lo, hi = _block(text)
    block = lines[lo : hi + 1]
    lines[lo : hi + 1] = [block[i % len(block)] for i in order]
    return "\n".join(lines)


def _stated(text: str) -> list[str]:
    lines, lo, hi = _block(text)
    return [line.split("#")[0].strip() for line in lines[lo : hi + 1]
            if line.split("#")[0].strip()]  # fmt: skip


def neutral_additions(text: str) -> list[str]:
    """Constraints the lowering does not plan around, for this program."""
    out = [
        "separation >= 5 m",
        "separation >= 15 m",
        "separation >= 40 m",
        "deadline 10 min",
        "deadline 90 min",
        "link UAV3 -- base <= 1000 m",
        "link UAV3 -- base <= 2000 m",
        "link UAV1 -- UAV3 <= 400 m",
        "link UAV1 -- UAV3 <= 900 m",
        "clearance >= 1 m",
    ]
    # exact duplicates; a second geofence is CRF-E103 (only one may be given), not neutral
    out += [c for c in _stated(text) if not c.startswith("geofence")]
    return out


def stricter_pairs(text: str) -> list[tuple[str, str]]:
    """(stated constraint, a stricter one of the same identity) for this program."""
    pairs = []
    for c in _stated(text):
        words = c.split()
        if words[0] == "deadline":
            pairs.append((c, f"deadline {float(words[1]) / 2:g} {words[2]}"))
        elif words[0] == "link" and words[-1] == "m":
            pairs.append((c, " ".join(words[:-2] + [f"{float(words[-2]) / 4:g}", "m"])))
        elif words[0] == "clearance":
            pairs.append((c, f"clearance >= {float(words[2]) + 20:g} m"))
    pairs.append(("", "separation >= 30 m"))
    return pairs


def _errors(v) -> list[tuple[str, str]]:
    return sorted((d.code, d.message) for d in v.diagnostics if d.is_error or d.code == "CRF-U901")


def _check_neutral(mission: str, seed: int, pick: int) -> None:
    text = (EXAMPLES / mission).read_text()
    extra = neutral_additions(text)[pick % len(neutral_additions(text))]
    before, after = _verify(text, seed), _verify(add_inline(text, extra), seed)
    assert after.plan is not None and before.plan is not None
    assert flight_digest(after.plan) == flight_digest(before.plan), extra
    assert not (before.verdict != "valid" and after.verdict == "valid"), extra
    if before.verdict == "invalid":
        assert after.verdict == "invalid", extra
    if after.verdict == "valid":  # every rule of the program before the addition still holds
        assert referee(before.program, after.plan, generate_scene(seed), KB) == [], extra
        assert referee(after.program, after.plan, generate_scene(seed), KB) == [], extra


def _check_permutation(mission: str, seed: int, order: list[int]) -> None:
    text = (EXAMPLES / mission).read_text()
    before, after = _verify(text, seed), _verify(permuted(text, order), seed)
    assert flight_digest(after.plan) == flight_digest(before.plan)
    assert before.verdict == after.verdict and _errors(before) == _errors(after)


def _check_stricter(mission: str, seed: int, pick: int) -> None:
    text = (EXAMPLES / mission).read_text()
    pairs = stricter_pairs(text)
    old, strict = pairs[pick % len(pairs)]
    dup = _verify(add_inline(text, strict), seed)
    if old:
        lines, lo, hi = _block(text)
        k = next(i for i in range(lo, hi + 1) if lines[i].split("#")[0].strip() == old)
        lines[k] = lines[k].replace(old, strict)
        alone = _verify("\n".join(lines), seed)
    else:
        alone = dup
    assert dup.verdict == alone.verdict, strict
    assert _errors(dup) == _errors(alone), strict
    if dup.plan is not None and alone.plan is not None:
        assert flight_digest(dup.plan) == flight_digest(alone.plan)
    if dup.verdict == "valid":
        assert referee(dup.program, dup.plan, generate_scene(seed), KB) == []


missions = st.sampled_from(MISSIONS)


def _order(text_len: int, perm: list[int]) -> list[int]:
    return [i for i in perm if i < text_len]


def _perm_for(mission: str, perm: list[int]) -> list[int]:
    text = (EXAMPLES / mission).read_text()
    _, lo, hi = _block(text)
    return _order(hi - lo + 1, perm)


@QUICK
@given(missions, st.sampled_from(SEEDS), st.integers(0, 40))
def test_a_constraint_not_planned_around_keeps_the_plan_and_never_validates(mission, seed, pick):
    _check_neutral(mission, seed, pick)


@QUICK
@given(missions, st.sampled_from(SEEDS), st.permutations(list(range(12))))
def test_permuting_the_constraints_block_keeps_the_plan(mission, seed, perm):
    _check_permutation(mission, seed, _perm_for(mission, list(perm)))


@QUICK
@given(missions, st.sampled_from(SEEDS), st.integers(0, 40))
def test_a_stricter_duplicate_acts_as_the_stricter_rule_alone(mission, seed, pick):
    _check_stricter(mission, seed, pick)


@pytest.mark.slow
@SLOW
@given(missions, st.sampled_from(SLOW_SEEDS), st.integers(0, 40))
def test_slow_neutral_additions(mission, seed, pick):
    _check_neutral(mission, seed, pick)


@pytest.mark.slow
@SLOW
@given(missions, st.sampled_from(SLOW_SEEDS), st.permutations(list(range(12))))
def test_slow_permutations(mission, seed, perm):
    _check_permutation(mission, seed, _perm_for(mission, list(perm)))


@pytest.mark.slow
@SLOW
@given(missions, st.sampled_from(SLOW_SEEDS), st.integers(0, 40))
def test_slow_stricter_duplicates(mission, seed, pick):
    _check_stricter(mission, seed, pick)
