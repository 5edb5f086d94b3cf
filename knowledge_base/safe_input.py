"""Bounded, traceback-free reading of scene (JSON) and knowledge-base (YAML) files.

Every failure is a problem string naming the place: `line L column C: ...` where the parser
gives one, else the field path (`area.max[0]: ...`). The limits are generous for real files
and stop the inputs that used to crash or exhaust the loaders (issue 20, item 5):

- a file is at most MAX_FILE_BYTES (16 MiB) and must be UTF-8 text;
- containers nest at most MAX_DEPTH levels (a real scene needs 4, a KB file 5);
- an integer has at most MAX_INT_DIGITS digits (Python refuses to convert 4,300+);
- floats are finite (`1e400`, `NaN`, `Infinity` and YAML's `.inf` are refused);
- a YAML document has no aliases (`*name`): shared nodes would let a small file expand
  exponentially when the KB is serialised for its digest;
- YAML values are plain data: text, numbers, true/false, null, lists and mappings with
  text keys (a bare date or `!!binary` is refused, not carried into the KB's digest).
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Any

import yaml

from knowledge_base._fields import join

MAX_FILE_BYTES = 16 * 1024 * 1024
MAX_DEPTH = 64
MAX_INT_DIGITS = 100
MAX_PROBLEMS = 20


class InputError(Exception):
    """A file that cannot be read as plain data; `problems` each name a place and a reason."""

    def __init__(self, problems: list[str]) -> None:
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class OversizedInt:
    """Stands for an integer literal too long to convert, so the field can be named later."""

    def __init__(self, digits: int) -> None:
        self.digits = digits

    def __repr__(self) -> str:
        return f"<an integer of {self.digits} digits>"


def read_text(path: Path, limit: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of a file of at most `limit` bytes; raises InputError otherwise.

    Reads at most limit + 1 bytes, so /dev/zero or a pipe cannot exhaust memory."""
    try:
        with path.open("rb") as f:
            data = f.read(limit + 1)
    except OSError as exc:
        raise InputError([f"cannot read the file: {exc.strerror or exc}"]) from None
    if len(data) > limit:
        raise InputError([f"the file is larger than the {_size(limit)} limit"])
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line, column = _line_column(data, exc.start)
        raise InputError(
            [f"line {line} column {column}: not UTF-8 text (byte 0x{data[exc.start]:02x})"]
        ) from None


def _size(n: int) -> str:
    return f"{n // (1024 * 1024)} MiB" if n >= 1024 * 1024 else f"{n} bytes"


def _line_column(text: bytes | str, offset: int) -> tuple[int, int]:
    nl = b"\n" if isinstance(text, bytes) else "\n"
    head = text[:offset]
    return head.count(nl) + 1, offset - (head.rfind(nl) + 1) + 1


def _json_int(text: str) -> int | OversizedInt:
    digits = len(text.lstrip("-"))
    return OversizedInt(digits) if digits > MAX_INT_DIGITS else int(text)


class DuplicateKeyError(ValueError):
    """A JSON object gives one key twice."""


def unique_keys(pairs: list[tuple[str, Any]]) -> dict:
    """json.loads' object_pairs_hook for an object whose keys are unique: json.loads would keep
    the last value of a repeated key and drop the others without a word (DuplicateKeyError)."""
    out: dict = {}
    for key, value in pairs:
        if key in out:
            raise DuplicateKeyError(
                f"the document: the key {json.dumps(key)} is given twice in one object "
                f"({_brief(out[key])}, then {_brief(value)})"
            )
        out[key] = value
    return out


def _brief(value: Any) -> str:
    text = json.dumps(value) if isinstance(value, _SCALARS + (float,)) else type(value).__name__
    return text if len(text) <= 40 else text[:37] + "..."


def load_json(text: str) -> Any:
    """Parse JSON text into plain data that `check_plain` accepts; raises InputError."""
    try:
        data = json.loads(text, parse_int=_json_int, object_pairs_hook=unique_keys)
    except DuplicateKeyError as exc:
        raise InputError([str(exc)]) from None
    except json.JSONDecodeError as exc:
        raise InputError(
            [f"line {exc.lineno} column {exc.colno}: not valid JSON: {exc.msg}"]
        ) from None
    except RecursionError:
        raise InputError([_too_deep(text)]) from None
    check_plain(data)
    return data


class _PlainLoader(yaml.SafeLoader):
    """The safe loader, with integers too long to convert kept as OversizedInt."""

    def construct_yaml_int(self, node: yaml.Node) -> Any:
        value = str(node.value)
        if sum(c.isdigit() for c in value) > MAX_INT_DIGITS:
            return OversizedInt(sum(c.isdigit() for c in value))
        return super().construct_yaml_int(node)

    def construct_mapping(self, node: yaml.Node, deep: bool = False) -> Any:
        # PyYAML keeps the last value of a repeated key and drops the others without a word.
        if isinstance(node, yaml.MappingNode):
            first: dict[str, int] = {}
            for key_node, _ in node.value:
                if not isinstance(key_node, yaml.ScalarNode):
                    continue
                if key_node.value in first:
                    raise yaml.constructor.ConstructorError(
                        None,
                        None,
                        f"the key {key_node.value!r} is given twice (first at line "
                        f"{first[key_node.value]})",
                        key_node.start_mark,
                    )
                first[key_node.value] = key_node.start_mark.line + 1
        return super().construct_mapping(node, deep)

    def construct_object(self, node: yaml.Node, deep: bool = False) -> Any:
        # PyYAML lets ValueError escape for values it resolves but cannot build (`2020-13-45`
        # as a date); give them the node's line like any other YAML error.
        try:
            return super().construct_object(node, deep)
        except (ValueError, OverflowError) as exc:
            raise yaml.constructor.ConstructorError(None, None, str(exc), node.start_mark) from None


_PlainLoader.add_constructor("tag:yaml.org,2002:int", _PlainLoader.construct_yaml_int)


def load_yaml(text: str) -> Any:
    """Parse one YAML document into plain data that `check_plain` accepts; raises InputError."""
    try:
        data = yaml.load(text, Loader=_PlainLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        raise InputError([_yaml_problem(exc, text)]) from None
    except RecursionError:
        raise InputError([_too_deep(text)]) from None
    check_plain(data)
    return data


def _yaml_problem(exc: yaml.YAMLError, text: str) -> str:
    if isinstance(exc, yaml.reader.ReaderError):  # a control character; position is an index
        line, column = _line_column(text, exc.position)
        return f"line {line} column {column}: not valid YAML: control character {exc.character!r}"
    mark = getattr(exc, "problem_mark", None)
    where = f"line {mark.line + 1} column {mark.column + 1}: " if mark else ""
    return f"{where}not valid YAML: {getattr(exc, 'problem', None) or exc}"


# Strings are skipped so that brackets inside them do not count; good enough to point at
# the place where nesting first goes past the limit.
_NESTING = re.compile(r'"(?:[^"\\]|\\.)*"|[\[\]{}]')


def _too_deep(text: str) -> str:
    depth = 0
    for m in _NESTING.finditer(text):
        token = m.group()
        if token in "[{":
            depth += 1
            if depth > MAX_DEPTH:
                line, column = _line_column(text, m.start())
                return f"line {line} column {column}: nested deeper than {MAX_DEPTH} levels"
        elif token in "]}":
            depth -= 1
    return f"nested deeper than {MAX_DEPTH} levels"


_SCALARS = (str, bool, int, type(None))


def check_plain(data: Any, shared_ok: bool = False) -> None:
    """Raise InputError unless `data` is finite, bounded plain data (see the module's list).

    Iterative, so that it is safe on any depth. A container met twice is a YAML alias, unless
    `shared_ok` (data built in Python, where reusing a list is ordinary)."""
    problems: list[str] = []
    seen: set[int] = set()
    stack: list[tuple[Any, str, int]] = [(data, "", 0)]
    while stack and len(problems) < MAX_PROBLEMS:
        value, path, depth = stack.pop()
        where = path or "the document"
        if isinstance(value, dict | list | tuple):
            if id(value) in seen and not shared_ok:
                problems.append(f"{where}: a YAML alias is not allowed (write the value out)")
                continue
            seen.add(id(value))
            if depth >= MAX_DEPTH:
                problems.append(f"{where}: nested deeper than {MAX_DEPTH} levels")
                continue
            if not isinstance(value, dict):
                stack.extend(
                    (v, join(path, i), depth + 1) for i, v in reversed(list(enumerate(value)))
                )
                continue
            for key in reversed(list(value)):
                if not isinstance(key, str):
                    problems.append(f"{where}: the key {key!r} must be text (quote it)")
                else:
                    stack.append((value[key], join(path, key), depth + 1))
        elif isinstance(value, OversizedInt):
            problems.append(f"{where}: an integer of {value.digits} digits is out of range")
        elif isinstance(value, float):
            if not math.isfinite(value):
                problems.append(f"{where}: not a finite number (too large, NaN or Infinity)")
        elif not isinstance(value, _SCALARS):
            kind = type(value).__name__
            problems.append(
                f"{where}: expected text, a number, true/false, a list or a mapping, "
                f"got a {kind} (quote it to make it text)"
            )
    if problems:
        raise InputError(problems)
