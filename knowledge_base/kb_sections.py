"""Parsers of the knowledge-base files' sections (limits, sensors, fleet, rules, objectives,
tactics, exemplars) into the typed objects of kb_model, each problem named by its field."""

from __future__ import annotations

import math
from typing import Any

from dsl.codes import CODES
from knowledge_base._fields import Reader, join, show
from knowledge_base.kb_model import (
    PAYLOADS,
    ROLES,
    Exemplar,
    Limits,
    Objective,
    Reasoning,
    Rule,
    SensorSpec,
    Tactic,
    TacticParameter,
    UavSpec,
)
from knowledge_base.units import UnitError, parse_quantity

# A camera's footprint radius is altitude x tan(fov / 2): it grows without bound near 180 deg.
MAX_FIELD_OF_VIEW_RAD = 3.1


def listing(r: Reader, data: Any) -> list:
    if not isinstance(data, list):
        r.problem("", f"expected a list of entries, got {show(data)}")
        return []
    return data


def unique(r: Reader, names: list[str], what: str) -> None:
    seen = set()
    for name in names:
        if name in seen:
            r.problem(name, f"duplicate {what}")
        seen.add(name)


def _quantity(r: Reader, d: dict, key: str, path: str, kind: str) -> float | None:
    if key not in d:
        return None
    try:
        return parse_quantity(d[key], kind)
    except UnitError as exc:
        r.problem(join(path, key), str(exc))
        return None


LIMIT_KINDS = {
    "cruise_speed": "speed",
    "climb_rate": "speed",
    "descent_rate": "speed",
    "acceleration": "acceleration",
    "endurance": "time",
    "reserve": "fraction",
    "lane_overlap": "fraction",
    "airframe_radius": "length",
    "tracking_margin": "length",
    "collision_distance": "length",
    "default_clearance": "length",
    "safe_transit_altitude": "length",
    "mapping_margin": "length",
    "detour_allowance": "time",
    "base_area_radius": "length",
    "relay_link": "length",
    "relay_base": "length",
}


def limits_from(r: Reader, data: Any) -> Limits | None:
    d = r.obj(data, "", tuple(LIMIT_KINDS) + ("sensors",))
    if d is None:
        return None
    v = {key: _quantity(r, d, key, "", kind) for key, kind in LIMIT_KINDS.items()}
    for key, value in v.items():
        if value is not None and value <= 0 and key not in ("reserve", "lane_overlap"):
            r.problem(key, f"must be > 0, got {show(d[key])}")
    for key in ("reserve", "lane_overlap"):
        if v[key] is not None and not 0 <= v[key] < 1:
            r.problem(key, f"must be in 0 % .. 100 % (exclusive), got {show(d[key])}")
    sensors = _sensors_from(r, d.get("sensors"))
    if None in v.values() or sensors is None:
        return None
    return Limits(
        cruise_speed_mps=v["cruise_speed"],
        max_speed_mps=v["cruise_speed"],  # replaced by the fleet's slowest limit after loading
        climb_rate_mps=v["climb_rate"],
        descent_rate_mps=v["descent_rate"],
        accel_mps2=v["acceleration"],
        endurance_s=v["endurance"],
        reserve_fraction=v["reserve"],
        sensors=sensors,
        lane_overlap=v["lane_overlap"],
        airframe_radius_m=v["airframe_radius"],
        tracking_margin_m=v["tracking_margin"],
        collision_distance_m=v["collision_distance"],
        default_clearance_m=v["default_clearance"],
        safe_transit_altitude_m=v["safe_transit_altitude"],
        mapping_margin_m=v["mapping_margin"],
        detour_allowance_s=v["detour_allowance"],
        base_area_radius_m=v["base_area_radius"],
        relay_link_m=v["relay_link"],
        relay_base_m=v["relay_base"],
    )


def _sensors_from(r: Reader, data: Any) -> dict[str, SensorSpec] | None:
    d = r.obj(data, "sensors", ("scene", "infrared"))
    if d is None:
        return None
    out = {}
    for name, value in d.items():
        path = join("sensors", str(name))
        s = r.obj(value, path, ("field_of_view",), ("maps", "detection_threshold"))
        if s is None:
            continue
        fov = _quantity(r, s, "field_of_view", path, "angle")
        if fov is not None and not 0 < fov < MAX_FIELD_OF_VIEW_RAD:
            r.problem(
                join(path, "field_of_view"),
                f"must be more than 0 and less than {math.degrees(MAX_FIELD_OF_VIEW_RAD):.1f} "
                f"deg, got {show(s['field_of_view'])}",
            )
        maps = r.boolean(s, "maps", path, default=False)
        threshold = r.number(s, "detection_threshold", path, default=None)
        if threshold is not None and not 0 <= threshold <= 1:
            r.problem(
                join(path, "detection_threshold"), f"must be in [0, 1], got {show(threshold)}"
            )
        if fov is not None:
            out[name] = SensorSpec(name, fov, bool(maps), threshold)
    infrared = d.get("infrared")
    if isinstance(infrared, dict) and infrared.get("maps"):
        r.problem("sensors.infrared.maps", "the infrared camera does not map the ground")
    return out if len(out) == len(d) else None


def fleet_from(r: Reader, data: Any, limits: Limits | None) -> dict[str, UavSpec] | None:
    if not isinstance(data, dict) or not data:
        r.problem("", f"expected a mapping of UAV id to its spec, got {show(data)}")
        return None
    out = {}
    for uid, value in data.items():
        path = join("", str(uid))  # a UAV id that is not a name is quoted
        u = r.obj(value, path, ("role", "max_speed", "payload", "duty", "duty_band"))
        if u is None:
            continue
        role = r.string(u, "role", path)
        if role is not None and role not in ROLES:
            r.problem(join(path, "role"), f"expected one of {', '.join(ROLES)}, got {show(role)}")
        speed = _quantity(r, u, "max_speed", path, "speed")
        payload = _payload(r, u.get("payload"), join(path, "payload"))
        duty = r.string(u, "duty", path)
        band = _band(r, u.get("duty_band"), join(path, "duty_band"))
        cruise = limits.cruise_speed_mps if limits else None
        if speed is not None and cruise is not None and cruise > speed:
            r.problem(join(path, "max_speed"), f"below the cruise speed ({cruise} m/s)")
        if None not in (role, speed, payload, duty, band, cruise):
            out[str(uid)] = UavSpec(str(uid), role, speed, cruise, payload, duty, band)
    return out


def _payload(r: Reader, value: Any, path: str) -> tuple[str, ...] | None:
    if not isinstance(value, list) or not value or not all(v in PAYLOADS for v in value):
        r.problem(path, f"expected a list of {', '.join(PAYLOADS)}, got {show(value)}")
        return None
    return tuple(value)


def _band(r: Reader, value: Any, path: str) -> tuple[float, float] | None:
    if not isinstance(value, list) or len(value) != 2:
        r.problem(path, f"expected [LOW, HIGH] altitudes such as [10 m, 30 m], got {show(value)}")
        return None
    try:
        low, high = (parse_quantity(v, "length") for v in value)
    except UnitError as exc:
        r.problem(path, str(exc))
        return None
    if not 0 <= low < high:
        r.problem(path, f"expected 0 <= LOW < HIGH, got {show(value)}")
        return None
    return (low, high)


def _strings(r: Reader, d: dict, key: str, path: str) -> tuple[str, ...] | None:
    value = d.get(key)
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        r.problem(join(path, key), f"expected a list of strings, got {show(value)}")
        return None
    return tuple(value)


def rules_from(r: Reader, data: Any) -> list[Rule]:
    out = []
    for i, item in enumerate(listing(r, data)):
        path = f"[{i}]"
        d = r.obj(item, path, ("id", "name", "text", "applies_to", "limits", "codes"))
        if d is None:
            continue
        rid, name, text = (
            r.integer(d, "id", path),
            r.string(d, "name", path),
            r.string(d, "text", path),
        )
        roles, limits = _strings(r, d, "applies_to", path), _strings(r, d, "limits", path)
        codes = _strings(r, d, "codes", path)
        for lim in limits or ():
            if lim not in LIMIT_KINDS:
                r.problem(join(path, "limits"), f"{lim!r} is not a limit of limits.yaml")
        for code in codes or ():
            _check_code(r, join(path, "codes"), code)
        if None not in (rid, name, text, roles, limits, codes):
            out.append(Rule(rid, name, text, roles, limits, codes))
    unique(r, [str(x.id) for x in out], "rule id")
    return out


def _check_code(r: Reader, path: str, code: str) -> None:
    if code not in CODES:
        r.problem(path, f"{code!r} is not a diagnostic code")


def objectives_from(r: Reader, data: Any) -> list[Objective]:
    out = []
    optional = ("sensor", "region", "min_coverage", "rules", "code", "text")
    for i, item in enumerate(listing(r, data)):
        path = f"[{i}]"
        d = r.obj(item, path, ("name", "kind", "role"), optional)
        if d is None:
            continue
        name, kind, role = (r.string(d, k, path) for k in ("name", "kind", "role"))
        if kind not in ("coverage", "rules", "quality"):
            r.problem(join(path, "kind"), f"expected coverage, rules or quality, got {show(kind)}")
        cov = _quantity(r, d, "min_coverage", path, "fraction")
        if kind == "coverage" and (cov is None or not 0 < cov <= 1):
            r.problem(
                join(path, "min_coverage"), "a coverage objective needs 0 % < min_coverage <= 100 %"
            )
        rules = d.get("rules", [])
        if not isinstance(rules, list) or not all(
            isinstance(x, int) and 1 <= x <= 7 for x in rules
        ):
            r.problem(join(path, "rules"), f"expected rule numbers 1-7, got {show(rules)}")
            rules = []
        code = r.string(d, "code", path, default=None)
        if code:
            _check_code(r, join(path, "code"), code)
        sensor, region = (
            r.string(d, "sensor", path, default=None),
            r.string(d, "region", path, default=None),
        )
        text = r.string(d, "text", path, default="")
        if None not in (name, kind, role):
            out.append(Objective(name, kind, role, sensor, region, cov, tuple(rules), code, text))
    return out


def tactics_from(r: Reader, data: Any) -> list[Tactic]:
    out = []
    keys = ("name", "duty", "roles", "task_types", "keywords", "when", "parameters", "template")
    for i, item in enumerate(listing(r, data)):
        path = f"[{i}]"
        d = r.obj(item, path, keys)
        if d is None:
            continue
        name, duty = r.string(d, "name", path), r.string(d, "duty", path)
        when, template = r.string(d, "when", path), r.string(d, "template", path)
        roles = _strings(r, d, "roles", path)
        for role in roles or ():
            if role not in ROLES:
                r.problem(join(path, "roles"), f"{role!r} is not a role ({', '.join(ROLES)})")
        types, words = _strings(r, d, "task_types", path), _strings(r, d, "keywords", path)
        params = _parameters(r, d.get("parameters"), join(path, "parameters"))
        if None not in (name, duty, when, template, roles, types, words, params):
            out.append(Tactic(name, duty, roles, types, words, when, params, template))
    unique(r, [t.name for t in out], "tactic name")
    return out


def _parameters(r: Reader, value: Any, path: str) -> tuple[TacticParameter, ...] | None:
    if not isinstance(value, dict):
        r.problem(
            path, f"expected a mapping of parameter name to {{default, text}}, got {show(value)}"
        )
        return None
    out = []
    for name, spec in value.items():
        p = r.obj(spec, join(path, str(name)), ("default",), ("text",))
        if p is not None:
            out.append(TacticParameter(str(name), p.get("default"), str(p.get("text", ""))))
    return tuple(out)


def exemplar_from(r: Reader, item: Any, path: str) -> Exemplar | None:
    keys = ("id", "intent", "task_type", "keywords", "reasoning", "program", "scene")
    d = r.obj(item, path, keys)
    if d is None:
        return None
    eid, intent = r.string(d, "id", path), r.string(d, "intent", path)
    task_type, program = r.string(d, "task_type", path), r.string(d, "program", path)
    words = _strings(r, d, "keywords", path)
    rp = join(path, "reasoning")
    rs = r.obj(d.get("reasoning"), rp, ("analyze", "retrieve", "assign", "sequence"))
    steps = (
        [r.string(rs, k, rp) for k in ("analyze", "retrieve", "assign", "sequence")]
        if rs
        else [None]
    )
    sc = r.obj(d.get("scene"), join(path, "scene"), ("seed",))
    seed = r.integer(sc, "seed", join(path, "scene")) if sc else None
    if program is not None and (not program.endswith(".crf") or "/" in program or "\\" in program):
        r.problem(
            join(path, "program"), f"expected a .crf file name in exemplars/, got {show(program)}"
        )
        program = None
    if None in (eid, intent, task_type, program, words, seed, *steps):
        return None
    return Exemplar(eid, intent, task_type, words, Reasoning(*steps), program, "", seed)
