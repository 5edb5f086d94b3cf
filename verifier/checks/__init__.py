"""The plan checks, one module per rule; each has CODES and `check(ctx) -> list[Diagnostic]`."""

from __future__ import annotations

from importlib import import_module

# In report order; each name is a module of this package.
CHECK_MODULES = (
    "timing",
    "landing",
    "clearance",
    "separation",
    "altitude",
    "unmapped",
    "geofence",
    "avoid",
    "wind",
    "links",
    "cover",
    "duty",
)
# Run after those when asked (`check(..., flyable=True)`, as `verify` and the fault bench do):
# the whole-plan flyability of a compiled plan (a finding is a compiler defect, CRF-U901).
FLYABLE_MODULE = "flyable"


def all_checks():
    """The check modules, imported, in CHECK_MODULES order."""
    return [import_module(f"verifier.checks.{name}") for name in CHECK_MODULES]
