"""CRF-E501 / CRF-E502: the cover objectives (scene: mapping, infrared: search) on the flyable
part of their region; the achieved fraction and the exclusion go into the report."""

from __future__ import annotations

from dsl.diagnostics import Counterexample, Diagnostic
from verifier.checks.context import Context
from verifier.checks.wind import known_zones
from verifier.geometry.coverage import coverage_of

CODES = ("CRF-E501", "CRF-E502")


def check(ctx: Context) -> list[Diagnostic]:
    """Each cover rule; results are kept on ctx.coverage for the report."""
    out = []
    results = []
    zones = known_zones(ctx)
    cache: dict = {}  # objectives on the same region share its raster
    for rule in ctx.rules.covers:
        res, miss = coverage_of(
            ctx.plan, rule, ctx.rules.avoids, zones, ctx.rules.wind.margin_m, cache=cache
        )
        results.append(res)
        if res.achieved + 1e-12 >= res.required:
            continue
        code = "CRF-E501" if rule.sensor == "scene" else "CRF-E502"
        what = "mapping" if rule.sensor == "scene" else "search"
        excl = (
            f", {res.excluded_area_m2:.0f} m2 excluded as not flyable"
            if res.excluded_area_m2 > 0
            else ""
        )
        where = f"; for example ({miss[0]:.0f}, {miss[1]:.0f}) is not covered" if miss else ""
        msg = (
            f"{what} coverage of {rule.label} with {rule.sensor} is {100 * res.achieved:.1f} %, "
            f"required {100 * res.required:.0f} % (of {res.flyable_area_m2:.0f} m2 flyable"
            f"{excl}){where}"
        )
        cex = Counterexample(
            value=res.achieved,
            limit=res.required,
            extra={"excluded_area_m2": round(res.excluded_area_m2, 1), "cell_m": res.cell_m},
        )
        out.append(Diagnostic(code, msg, rule.span, (), _hint(rule), cex))
    ctx.coverage = results
    return out


def _hint(rule) -> str:
    if rule.sensor == "scene":
        return f"scan the whole of {rule.label} with the scene camera"
    return f"scan the whole of {rule.label} with infrared, with the default lane spacing"
