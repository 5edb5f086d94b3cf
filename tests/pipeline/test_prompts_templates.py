"""Prompt templates: every slot filled, none unknown, and the reference in step with the grammar."""

from __future__ import annotations

import re

import pytest

import dsl
import prompts
from crf_compiler.llm import generation_grammar

SAMPLE = {
    "history": "(none)",
    "task_types": "mapping, search",
    "utterance": "map the zone",
    "world": "3 UAVs on the ground",
    "exemplar": "mission ...",
    "intent": "<intent/>",
    "knowledge": "rules",
    "scene": "scene-0001",
    "analysis": "map first",
    "tactics": "lawnmower",
    "tasks": "mapping by UAV1",
    "sequence": "mapping then searching",
    "program": "mission",
    "diagnostics": "CRF-E001 at 3:5",
    "feedback": "avoid sector B",
}


@pytest.mark.parametrize("name", prompts.TEMPLATES)
def test_every_template_renders_with_no_slot_left(name):
    wanted = prompts.slots_of(name)
    assert wanted, f"{name} has no slots"
    text = prompts.render(name, **{k: SAMPLE[k] for k in wanted if k in SAMPLE})
    assert "$" not in text
    if "grammar" in wanted:
        assert generation_grammar().lark in text
    if "language_reference" in wanted:
        assert prompts.language_reference() in text


def test_missing_empty_and_unknown_slots_fail():
    with pytest.raises(prompts.PromptError, match="diagnostics.*not given"):
        prompts.render("repair", program="x")
    with pytest.raises(prompts.PromptError, match="program.*empty"):
        prompts.render("repair", program="  ", diagnostics="d")
    with pytest.raises(prompts.PromptError, match="no slot.*colour"):
        prompts.render("repair", program="p", diagnostics="d", colour="red")
    with pytest.raises(prompts.PromptError, match="unknown prompt template"):
        prompts.render("nope")


def test_algorithm_1_stages_all_have_templates():
    for stage in (
        "analyze",
        "tactics",
        "decompose",
        "sequence",
        "generate",
        "repair",
        "ground",
        "feedback",
    ):
        assert stage in prompts.TEMPLATES


def test_reference_names_every_keyword_of_the_grammar():
    keywords = set(re.findall(r'"([a-z_]+)"', dsl.grammar_text()))
    keywords |= {"m/s", "km", "min", "%", "lawnmower", "spiral", "perimeter", "scene", "infrared"}
    reference = prompts.language_reference()
    words = set(re.findall(r"m/s|%|[a-z_]+", reference))
    missing = sorted(keywords - words)
    assert not missing, f"language reference lacks keywords: {missing}"
