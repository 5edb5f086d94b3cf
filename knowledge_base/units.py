"""Quantities written with their units in the knowledge base ("10 m/s", "60 min"), read as SI floats."""

from __future__ import annotations

import math
import re

from knowledge_base._fields import MAX_MAGNITUDE

# kind -> {unit: factor to SI}
UNITS: dict[str, dict[str, float]] = {
    "length": {"m": 1.0, "km": 1000.0},
    "speed": {"m/s": 1.0, "km/h": 1000.0 / 3600.0},
    "time": {"s": 1.0, "min": 60.0, "h": 3600.0},
    "acceleration": {"m/s^2": 1.0},
    "angle": {"deg": math.pi / 180.0, "rad": 1.0},
    "fraction": {"%": 0.01},
}
_QUANTITY = re.compile(r"^\s*(-?\d+(?:\.\d+)?(?:[eE][-+]?\d+)?)\s*([A-Za-z/%^0-9]+)\s*$")


class UnitError(ValueError):
    """A value that is not a quantity of the expected kind; the message says what was expected."""


def expected(kind: str) -> str:
    """`a speed (m/s, km/h)` for messages."""
    article = "an" if kind[0] in "aeiou" else "a"
    return f"{article} {kind} ({', '.join(UNITS[kind])})"


def parse_quantity(value: object, kind: str) -> float:
    """The SI value of `value` ("9.5 m/s") as a quantity of `kind`; raises UnitError."""
    if isinstance(value, bool) or not isinstance(value, str):
        raise UnitError(f"expected {expected(kind)} written with its unit, got {value!r}")
    m = _QUANTITY.match(value)
    if not m:
        raise UnitError(f"expected {expected(kind)}, got {value!r}")
    number, unit = float(m.group(1)), m.group(2)
    if unit not in UNITS[kind]:
        known = next((k for k, units in UNITS.items() if unit in units), None)
        what = f"a unit of {known}" if known else "not a unit"
        raise UnitError(f"expected {expected(kind)}, got {value!r} ({unit!r} is {what})")
    si = number * UNITS[kind][unit]
    if not math.isfinite(si) or abs(si) > MAX_MAGNITUDE:
        raise UnitError(f"{value!r} is out of range (at most {MAX_MAGNITUDE:,.0f} in SI units)")
    return si
