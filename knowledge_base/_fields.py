"""Typed field reading that collects problems (`path: reason`) instead of raising tracebacks."""

from __future__ import annotations

import json
import math
import re
from typing import Any

_MISSING = object()

# The largest magnitude a number in a scene or KB file may have (in its SI unit: 1,000 km,
# 11.6 days). Real files stay far below it; past it sums and distances lose all precision
# and, near 1e308, overflow to infinity inside the geometry.
MAX_MAGNITUDE = 1e6


def show(value: Any) -> str:
    """A value as the user wrote it, for messages: JSON where possible."""
    try:
        text = json.dumps(_tidy(value), ensure_ascii=False)
    except (TypeError, ValueError):
        text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _tidy(value: Any) -> Any:
    """Integral floats as ints (5.0 -> 5), so messages echo what people write."""
    if isinstance(value, float) and value.is_integer():
        return int(value)
    if isinstance(value, list | tuple):
        return [_tidy(v) for v in value]
    return value


_NAME = re.compile(r"[A-Za-z_][\w-]*")


def join(path: str, key: str | int) -> str:
    """`a.b`, `a[2]`, `a["odd key"]`; the empty path is the document root.

    Keys that are not names are quoted, so that a key with `: ` or a newline in it cannot
    make a message ambiguous."""
    if isinstance(key, int):
        return f"{path}[{key}]"
    if not _NAME.fullmatch(key):
        return f"{path}[{json.dumps(key, ensure_ascii=False)}]"
    return f"{path}.{key}" if path else key


def is_number(value: Any) -> bool:
    """A finite int or float, never a bool."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    return isinstance(value, int) or math.isfinite(value)  # isfinite(10**400) would overflow


class Reader:
    """Reads typed fields out of parsed JSON/YAML, appending a problem for every mistake."""

    def __init__(self) -> None:
        self.problems: list[str] = []

    def problem(self, path: str, reason: str) -> None:
        """Record one problem at `path` (the root when empty)."""
        self.problems.append(f"{path}: {reason}" if path else reason)

    def obj(
        self, value: Any, path: str, required: tuple[str, ...], optional: tuple[str, ...] = ()
    ) -> dict | None:
        """Check that `value` is a mapping with the required keys and no unknown ones."""
        if not isinstance(value, dict):
            self.problem(path, f"expected an object, got {show(value)}")
            return None
        for key in required:
            if key not in value:
                self.problem(join(path, key), "missing (required)")
        allowed = set(required) | set(optional)
        for key in value:
            if key not in allowed:
                names = ", ".join(sorted(allowed))
                self.problem(join(path, str(key)), f"unknown key (known keys: {names})")
        return value

    def number(self, d: dict, key: str, path: str, default: Any = _MISSING) -> float | None:
        """A number field; missing keys were already reported by `obj` unless a default exists."""
        if key not in d:
            return None if default is _MISSING else default
        value = d[key]
        if not is_number(value):
            self.problem(join(path, key), f"expected a number, got {show(value)}")
            return None
        if not self.in_range(join(path, key), value):
            return None
        return float(value)

    def in_range(self, path: str, value: float) -> bool:
        """False (and a problem) when |value| is above MAX_MAGNITUDE."""
        if abs(value) <= MAX_MAGNITUDE:
            return True
        text = repr(value) if isinstance(value, float) else show(value)  # 1e308 as written
        self.problem(path, f"{text} is out of range (at most {MAX_MAGNITUDE:,.0f} in size)")
        return False

    def integer(self, d: dict, key: str, path: str, default: Any = _MISSING) -> int | None:
        """An integer field."""
        if key not in d:
            return None if default is _MISSING else default
        value = d[key]
        if isinstance(value, bool) or not isinstance(value, int):
            self.problem(join(path, key), f"expected an integer, got {show(value)}")
            return None
        return value

    def string(self, d: dict, key: str, path: str, default: Any = _MISSING) -> str | None:
        """A non-empty string field."""
        if key not in d:
            return None if default is _MISSING else default
        value = d[key]
        if not isinstance(value, str) or not value.strip():
            self.problem(join(path, key), f"expected a non-empty string, got {show(value)}")
            return None
        return value

    def boolean(self, d: dict, key: str, path: str, default: Any = _MISSING) -> bool | None:
        """A true/false field."""
        if key not in d:
            return None if default is _MISSING else default
        value = d[key]
        if not isinstance(value, bool):
            self.problem(join(path, key), f"expected true or false, got {show(value)}")
            return None
        return value

    def vector(
        self, d: dict, key: str, path: str, sizes: tuple[int, ...], default: Any = _MISSING
    ) -> tuple[float, ...] | None:
        """A list of numbers whose length is one of `sizes`."""
        if key not in d:
            return None if default is _MISSING else default
        value = d[key]
        want = " or ".join(str(n) for n in sizes)
        names = {2: "[x, y]", 3: "[x, y, z]"}
        shape = " or ".join(names.get(n, f"{n} numbers") for n in sizes)
        if (
            not isinstance(value, list)
            or len(value) not in sizes
            or not all(is_number(v) for v in value)
        ):
            self.problem(join(path, key), f"expected {want} numbers {shape}, got {show(value)}")
            return None
        in_range = [self.in_range(join(join(path, key), i), v) for i, v in enumerate(value)]
        return tuple(float(v) for v in value) if all(in_range) else None

    def items(self, d: dict, key: str, path: str, limit: int | None = None) -> list:
        """A list field (missing: empty) of at most `limit` entries."""
        value = d.get(key, [])
        if not isinstance(value, list):
            self.problem(join(path, key), f"expected a list, got {show(value)}")
            return []
        if limit is not None and len(value) > limit:
            self.problem(join(path, key), f"at most {limit:,} entries, got {len(value):,}")
            return []
        return value
