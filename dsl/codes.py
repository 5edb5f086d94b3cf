"""The registry of every diagnostic code: its title, what it means, why it matters, a fix."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class CodeInfo:
    code: str
    title: str
    meaning: str
    why: str
    example: str
    fix: str

    @property
    def severity(self) -> str:
        if self.code in _INFORMATION:
            return "info"
        return {"E": "error", "W": "warning", "U": "unknown"}[self.code[4]]


# Codes that inform and ask for nothing (the spec lists CRF-W602 as information).
_INFORMATION = {"CRF-W602"}


def _c(code: str, title: str, meaning: str, why: str, example: str, fix: str) -> CodeInfo:
    return CodeInfo(code, title, meaning, why, example, fix)


_ALL = [
    _c(
        "CRF-E001",
        "syntax error",
        "The program does not follow the grammar of the mission language: a token came where "
        "another was expected. Quantities without a unit, a missing brace and `=` for `as` are "
        "the usual causes.",
        "A program that does not parse has no meaning; nothing about it can be checked.",
        "takeoff 80",
        "Give every quantity its unit: `takeoff 80 m`.",
    ),
    _c(
        "CRF-E002",
        "lexical error",
        "A character that starts no token, an unterminated string or a unit that does not exist.",
        "The parser cannot even split the text into words.",
        "takeoff 80 ft",
        "Use one of the language's units: m, km, s, min, m/s, %.",
    ),
    _c(
        "CRF-E101",
        "unknown or misbound UAV",
        "A UAV id that the knowledge base's fleet does not have, a UAV used by a task but not "
        "bound in the fleet block, or a UAV bound twice.",
        "Tasks must be given to aircraft that exist and have a declared role.",
        "task t by UAV9 { ... }",
        "Use a fleet id (UAV1, UAV2, UAV3) and bind it in `fleet { }`.",
    ),
    _c(
        "CRF-E102",
        "unknown or duplicate task",
        "A condition names a task that does not exist, or two tasks share a name.",
        "Dependencies between tasks must point at something real.",
        "task b by UAV2 after mapp.done { ... }",
        "Name an existing task: `after mapping.done`.",
    ),
    _c(
        "CRF-E103",
        "value of the wrong kind or out of range",
        "A quantity of the wrong kind for its place (a duration where a length is needed), a "
        "value outside its type's range (negative altitude, 120 %, zero radius), or the same "
        "setting given twice.",
        "Values are never converted or defaulted silently: a wrong unit is a wrong plan.",
        "takeoff 80 s",
        "Use a length: `takeoff 80 m`.",
    ),
    _c(
        "CRF-E104",
        "capability mismatch",
        "A UAV is asked to do what its role or payload cannot (a searcher mapping, infrared on "
        "the relay, a relay action on a UAV that is not a relay).",
        "A sensor that is not on board records nothing: the objective would silently fail.",
        "scan zone with infrared ... (by UAV3)",
        "Give the task to a UAV that carries the sensor.",
    ),
    _c(
        "CRF-E105",
        "unknown region or object",
        "A sector, region or object label that the scene does not define, or an object that is "
        "not known before flight.",
        "The plan cannot be placed on the map.",
        "scan sector Q ...",
        "Use a sector the scene names (A-D) or a quadrant (NE, NW, SW, SE).",
    ),
    _c(
        "CRF-E106",
        "impossible order of actions",
        "An airborne action before `takeoff`, `takeoff` while airborne, or an action after the "
        "UAV has landed without a new take-off.",
        "A UAV on the ground cannot scan; one in the air cannot take off.",
        "task t by UAV1 { scan zone ... }",
        "Start the UAV's first task with `takeoff H`.",
    ),
    _c(
        "CRF-E201",
        "deadlock",
        "Tasks wait on each other in a cycle (a task waiting on itself included).",
        "None of the tasks in the cycle can ever start.",
        "task a ... after b.done / task b ... after a.done",
        "Break the cycle.",
    ),
    _c(
        "CRF-E202",
        "condition that can never hold",
        "A condition that the plan never makes true, such as a coverage that the named task's "
        "scans never reach.",
        "Whatever waits on it waits forever.",
        "after mapping.covered(zone, 99%)",
        "Lower the threshold or cover more with the task.",
    ),
    _c(
        "CRF-E203",
        "deadline or endurance exceeded",
        "The plan ends after the deadline, or a UAV flies longer than its usable endurance "
        "(the detour allowance for provisional legs included).",
        "A UAV that runs out of battery falls out of the sky.",
        "deadline 10 min",
        "Give more time, split the work between UAVs, or scan a smaller region.",
    ),
    _c(
        "CRF-E204",
        "contradictory constraints",
        "Stated constraints contradict each other by themselves, before any action: two "
        "altitude bounds that leave no altitude, a deadline shorter than any flight.",
        "No plan can satisfy them; the conflicting statements are listed.",
        "altitude UAV2 >= 80 m / altitude UAV2 <= 50 m",
        "Remove or relax one of the statements.",
    ),
    _c(
        "CRF-E205",
        "not landed at its pad",
        "A UAV does not end the mission landed at its pad (rule 7).",
        "Every UAV that takes off must come home.",
        "a task list that ends in the air",
        "End the UAV's last task with `return`.",
    ),
    _c(
        "CRF-E301",
        "obstacle clearance violated",
        "A planned trajectory comes closer to a known obstacle than the clearance (airframe "
        "radius and tracking margin included).",
        "Collision with an obstacle is an immediate mission failure.",
        "goto (610, 380) altitude 20 m",
        "Fly higher than the obstacle or route around it.",
    ),
    _c(
        "CRF-E302",
        "separation violated",
        "Two airborne UAVs come closer than the stated separation, or the collision distance.",
        "Mid-air collisions destroy both aircraft.",
        "two UAVs scanning the same lanes at one altitude",
        "Separate them in altitude or time.",
    ),
    _c(
        "CRF-E303",
        "altitude bound violated",
        "An altitude bound or band of the program, or the ceiling, is broken.",
        "Altitude rules keep UAVs clear of terrain, each other and controlled airspace.",
        "altitude UAV3 <= 100 m with `takeoff 110 m`",
        "Fly within the stated bounds.",
    ),
    _c(
        "CRF-E304",
        "low over unmapped ground",
        "A UAV flies below an `over unmapped` bound (rule 2: the safe transit altitude) where "
        "the ground below has not been mapped yet.",
        "Unmapped ground may hide obstacles up to 45 m tall.",
        "searching starts before mapping.done",
        "Wait for the mapping: `after mapping.done`.",
    ),
    _c(
        "CRF-E305",
        "geofence left",
        "A UAV leaves the geofence (the operating area by default).",
        "Outside the geofence is airspace the mission has no clearance for.",
        "goto (1500, 0)",
        "Keep every point inside the operating area.",
    ),
    _c(
        "CRF-E306",
        "avoided region entered",
        "A UAV enters a region the program avoids, its margin included.",
        "The operator excluded that region for a reason.",
        "avoid sector B with a scan of the whole zone",
        "Scan only what may be flown.",
    ),
    _c(
        "CRF-E307",
        "active wind zone entered",
        "A UAV is inside a wind zone (its margin included) while the zone is active.",
        "Wind of 10-15 m/s pushes a small quadrotor off its track: mission failure.",
        "a lane through a known wind zone",
        "Add `avoid wind_zones margin 20 m`.",
    ),
    _c(
        "CRF-E308",
        "no route",
        "No route exists around the known obstacles and avoided regions.",
        "The UAV cannot get there safely.",
        "goto a point enclosed by avoided regions",
        "Relax an avoided region or pick another point.",
    ),
    _c(
        "CRF-E401",
        "link rule broken",
        "Two UAVs (or a UAV and the base) are farther apart than their link limit, or a UAV is "
        "out while the UAV it depends on is on the ground.",
        "Lost links mean lost telemetry and lost survivors' positions.",
        "link UAV2 -- UAV3 <= 400 m with UAV3 stationed at the base",
        "Let UAV3 `relay UAV1, UAV2`.",
    ),
    _c(
        "CRF-E402",
        "no relay track",
        "`relay` cannot keep its UAVs in range: at some time no position satisfies every link.",
        "The served UAVs are too far apart for one relay.",
        "two UAVs 900 m apart, link limit 400 m",
        "Keep the served UAVs closer together.",
    ),
    _c(
        "CRF-E501",
        "mapping coverage not met",
        "A `cover ... with scene` objective is not met by the plan.",
        "Unmapped ground stays unsafe to fly low over, and obstacles stay unknown.",
        "cover zone with scene >= 95% with a scan of one sector",
        "Scan the whole region.",
    ),
    _c(
        "CRF-E502",
        "search coverage not met",
        "A `cover ... with infrared` objective is not met by the plan.",
        "Survivors outside the searched area are not found.",
        "lanes spaced wider than the footprint",
        "Use the default spacing or a lower altitude.",
    ),
    _c(
        "CRF-W601",
        "outside the duty band",
        "A scan or orbit flies outside its role's duty band (the knowledge base's).",
        "The sensor is tuned for that band; elsewhere its data are worse.",
        "scan zone with infrared ... altitude 50 m",
        "Fly the searcher at 10-30 m.",
    ),
    _c(
        "CRF-W602",
        "provisional leg",
        "A low leg over ground that will have been mapped by then: it is re-routed around the "
        "obstacles mapping reveals, and re-verified before it is flown.",
        "The plan cannot know those obstacles yet; the runtime refines it.",
        "scan zone with infrared ... altitude 30 m after mapping.done",
        "Nothing to fix.",
    ),
    _c(
        "CRF-W603",
        "looser than the knowledge base",
        "A program rule is looser than the knowledge base's rule; the knowledge base's holds.",
        "A program can only tighten the rules.",
        "link UAV2 -- UAV3 <= 600 m",
        "Drop the rule or tighten it.",
    ),
    _c(
        "CRF-W604",
        "overlapping lanes",
        "Scan lanes overlap by more than half the footprint: flight time is wasted.",
        "Mission time matters in a rescue.",
        "spacing 10 m at altitude 30 m",
        "Use the default spacing.",
    ),
    _c(
        "CRF-U901",
        "check did not finish",
        "A check could not finish within its bounds (a solver hit its resource limit or "
        "answered unknown). The verdict is `unknown`, never valid.",
        "An unproven plan is not a safe plan.",
        "a relay with very many served waypoints",
        "Simplify the plan, or raise the bound.",
    ),
]

CODES: dict[str, CodeInfo] = {c.code: c for c in _ALL}


def severity_of(code: str) -> str:
    return CODES[code].severity


def explain(code: str) -> str | None:
    """The text `crf explain CODE` prints, or None for an unknown code."""
    info = CODES.get(code.upper()) or CODES.get("CRF-" + code.upper())
    if info is None:
        return None
    return (
        f"{info.code}: {info.title} ({info.severity})\n\n"
        f"{info.meaning}\n\nWhy it matters: {info.why}\n\n"
        f"Example:\n    {info.example}\n\nFix: {info.fix}\n"
    )
