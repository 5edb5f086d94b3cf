"""Hypothesis strategies that damage real scene and KB files, and the check on the errors."""

from __future__ import annotations

import json
import re

import yaml
from hypothesis import strategies as st

from knowledge_base.kb import builtin_kb_dir

# Every problem names a place: `line L column C: ...`, a field path, or (for the root)
# what the document should have been.
_KEY = r'(?:[A-Za-z_][\w-]*|\[(?:\d+|"(?:[^"\\]|\\.)*")\])'
PLACE = re.compile(
    rf"^(line \d+ column \d+: |the document: |{_KEY}(?:\.[A-Za-z_][\w-]*|{_KEY})*: "
    r"|the file is larger|cannot read the file|expected an object|expected a list of entries"
    r"|expected a mapping of UAV id)"
)

_JSON_VALUES = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**400), max_value=10**400)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=20),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=10,
)


def _paths(data, prefix=()):
    """Every (path, container) place in parsed data, the root first."""
    yield prefix
    if isinstance(data, dict):
        for k, v in data.items():
            yield from _paths(v, (*prefix, k))
    elif isinstance(data, list):
        for i, v in enumerate(data):
            yield from _paths(v, (*prefix, i))


def _set(data, path, value, delete=False):
    if not path:
        return value
    node = data
    for key in path[:-1]:
        node = node[key]
    if delete:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return data


@st.composite
def _flipped(draw, text: str) -> bytes:
    data = bytearray(text.encode("utf-8"))
    for _ in range(draw(st.integers(1, 4))):
        data[draw(st.integers(0, len(data) - 1))] = draw(st.integers(0, 255))
    return bytes(data)


@st.composite
def mutated_json(draw, text: str) -> bytes:
    """A real JSON/YAML file's text with bytes flipped, a field deleted or replaced, or nested."""
    how = draw(st.sampled_from(["flip", "delete", "replace", "nest"]))
    if how == "flip":
        return draw(_flipped(text))
    data = json.loads(text)
    places = list(_paths(data))
    path = draw(st.sampled_from(places[1:] if how == "delete" else places))
    if how == "delete":
        data = _set(data, path, None, delete=True)
    elif how == "replace":
        data = _set(data, path, draw(_JSON_VALUES))
    else:
        depth = draw(st.sampled_from([63, 64, 65, 500, 5000, 100_000]))
        nested = "[" * depth + "]" * depth
        return json.dumps(_set(data, path, "@@")).replace('"@@"', nested).encode("utf-8")
    try:
        return json.dumps(data).encode("utf-8")
    except ValueError:  # an int too long for str(): write it out by hand
        return json.dumps(_set(data, path, "@@")).replace('"@@"', "9" * 5000).encode("utf-8")


def assert_places(problems: list[str]) -> None:
    assert problems
    for p in problems:
        assert isinstance(p, str) and "\n" not in p and PLACE.match(p), p


KB_FILES = ("fleet.yaml", "limits.yaml", "rules.yaml", "objectives.yaml", "tactics.yaml")
_KB_TEXT = {n: (builtin_kb_dir() / n).read_text(encoding="utf-8") for n in KB_FILES}


@st.composite
def mutated_kb(draw) -> tuple[str, bytes]:
    """A KB file with bytes flipped in its YAML text, or its data (as JSON, which is YAML)
    with a field deleted, a value replaced by another type, or deep nesting."""
    name = draw(st.sampled_from(KB_FILES))
    if draw(st.booleans()):
        return name, draw(_flipped(_KB_TEXT[name]))
    return name, draw(mutated_json(json.dumps(yaml.safe_load(_KB_TEXT[name]))))
