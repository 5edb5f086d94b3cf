"""Prompt templates for every planning stage, read as package data, with checked slots."""

from prompts.loader import (
    TEMPLATES,
    PromptError,
    grammar_text,
    language_reference,
    render,
    slots_of,
    template_text,
)

__all__ = [
    "TEMPLATES",
    "PromptError",
    "grammar_text",
    "language_reference",
    "render",
    "slots_of",
    "template_text",
]
