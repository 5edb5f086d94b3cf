"""Load prompt templates with importlib.resources and fill their named `$slots`, strictly."""

from __future__ import annotations

import functools
from importlib import resources
from string import Template

# One template per stage of Algorithm 1, plus grounding, feedback and the system turn.
TEMPLATES = (
    "system",
    "ground",
    "analyze",
    "tactics",
    "decompose",
    "sequence",
    "generate",
    "repair",
    "feedback",
)


class PromptError(ValueError):
    """A template is unknown, or a slot is missing, empty or not in the template."""


@functools.cache
def template_text(name: str) -> str:
    """The raw text of template `name` (prompts/templates/<name>.md)."""
    if name not in TEMPLATES:
        raise PromptError(f"unknown prompt template {name!r}; known: {', '.join(TEMPLATES)}")
    return resources.files("prompts").joinpath(f"templates/{name}.md").read_text("utf-8")


def slots_of(name: str) -> frozenset[str]:
    """The slot names template `name` uses."""
    return frozenset(Template(template_text(name)).get_identifiers())


@functools.cache
def language_reference() -> str:
    """The concise language reference injected into prompts."""
    return resources.files("prompts").joinpath("language_reference.md").read_text("utf-8")


@functools.cache
def grammar_text() -> str:
    """The generation grammar (Lark) that constrains and documents what a planner may emit."""
    return resources.files("dsl").joinpath("grammar/mission_gen.lark").read_text("utf-8")


def render(name: str, **values: str) -> str:
    """Fill template `name`. `grammar` and `language_reference` default to the shipped files;
    every other slot must be given, non-empty; a value for a slot the template lacks is an error.
    """
    wanted = slots_of(name)
    defaults = {"grammar": grammar_text, "language_reference": language_reference}
    filled = {k: defaults[k]() for k in wanted & defaults.keys() if k not in values}
    filled.update(values)
    unknown = sorted(values.keys() - wanted)
    if unknown:
        raise PromptError(f"template {name!r} has no slot(s) {', '.join(unknown)}")
    missing = sorted(wanted - filled.keys())
    if missing:
        raise PromptError(f"template {name!r}: slot(s) {', '.join(missing)} not given")
    empty = sorted(k for k in wanted if not str(filled[k]).strip())
    if empty:
        raise PromptError(f"template {name!r}: slot(s) {', '.join(empty)} given empty")
    return Template(template_text(name)).substitute({k: str(filled[k]) for k in wanted})
