"""The compiled plan: per-UAV timed trajectories, task windows, and its stable JSON form (crf-plan/1)."""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import dataclass, field
from typing import Any

from dsl.span import Span

SENSORS = ("off", "scene", "infrared")
# A flown UAV (measured, simulated or reported) this far above its pad is in the air: the
# runtime, the recall and the in-flight continuation share it. Plans themselves are exact.
AIRBORNE_M = 0.3


def r3(x: float) -> float:
    """Round to 1 mm / 1 ms, the plan's fixed serialisation precision."""
    v = round(float(x), 3)
    return 0.0 if v == 0 else v


@dataclass(frozen=True, slots=True)
class Waypoint:
    """A UAV is at `p` at `t_s`; `sensor`, `task`, `provisional`, `span` describe the segment
    that starts here (to the next waypoint), which is flown in a straight line at constant speed."""

    t_s: float
    p: tuple[float, float, float]
    sensor: str = "off"
    task: str | None = None
    provisional: bool = False
    span: Span | None = None
    action: str | None = None  # the action kind that made the segment: "scan", "goto", ...

    def to_json(self) -> dict:
        out: dict[str, Any] = {
            "t_s": r3(self.t_s),
            "p": [r3(c) for c in self.p],
            "sensor": self.sensor,
            "task": self.task,
        }
        if self.provisional:
            out["provisional"] = True
        if self.action:
            out["action"] = self.action
        if self.span is not None:
            out["span"] = {
                "line": self.span.line,
                "column": self.span.column,
                "end_line": self.span.end_line,
                "end_column": self.span.end_column,
            }
        return out

    @classmethod
    def from_json(cls, d: Any, file: str = "<plan>", where: str = "waypoint") -> Waypoint:
        """A waypoint from its JSON form; PlanFormatError names the field (`where` is its path)."""
        d = _obj(d, where)
        span = None
        if d.get("span") is not None:
            s = _obj(d["span"], f"{where}.span")
            line, col = (
                _int(s.get("line"), f"{where}.span.line"),
                _int(s.get("column"), f"{where}.span.column"),
            )
            end_line = _int(s.get("end_line", line), f"{where}.span.end_line")
            end_col = _int(s.get("end_column", col + 1), f"{where}.span.end_column")
            span = Span(line, col, end_line, end_col, file)
        p = _vec3(d.get("p"), f"{where}.p")
        sensor = d.get("sensor", "off")
        if sensor not in SENSORS:
            raise PlanFormatError(f"{where}.sensor", f"one of {', '.join(SENSORS)}", sensor)
        return cls(
            _num(d.get("t_s"), f"{where}.t_s"),
            p,
            sensor,
            _opt_str(d.get("task"), f"{where}.task"),
            _bool(d.get("provisional", False), f"{where}.provisional"),
            span,
            _opt_str(d.get("action"), f"{where}.action"),
        )


@dataclass(frozen=True, slots=True)
class UavTrack:
    uav: str
    role: str
    waypoints: tuple[Waypoint, ...]

    def position(self, t_s: float) -> tuple[float, float, float]:
        """Linear interpolation; before the first waypoint and after the last the UAV rests."""
        wps = self.waypoints
        if t_s <= wps[0].t_s:
            return wps[0].p
        if t_s >= wps[-1].t_s:
            return wps[-1].p
        lo, hi = 0, len(wps) - 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if wps[mid].t_s <= t_s:
                lo = mid
            else:
                hi = mid
        a, b = wps[lo], wps[hi]
        dt = b.t_s - a.t_s
        s = 0.0 if dt <= 0 else (t_s - a.t_s) / dt
        return tuple(a.p[i] + s * (b.p[i] - a.p[i]) for i in range(3))  # type: ignore[return-value]

    def to_json(self) -> dict:
        return {"role": self.role, "waypoints": [w.to_json() for w in self.waypoints]}


@dataclass(frozen=True, slots=True)
class TaskWindow:
    name: str
    uav: str
    start_s: float
    end_s: float
    span: Span | None = None

    def to_json(self) -> dict:
        return {"uav": self.uav, "start_s": r3(self.start_s), "end_s": r3(self.end_s)}


@dataclass(frozen=True, slots=True)
class Plan:
    mission: str
    scene: str
    uavs: dict[str, UavTrack]
    tasks: dict[str, TaskWindow] = field(default_factory=dict)
    hashes: dict[str, str] = field(default_factory=dict)
    notes: tuple[str, ...] = ()  # the compiler's choices, in words, for the operator

    @property
    def duration_s(self) -> float:
        return max((t.waypoints[-1].t_s for t in self.uavs.values()), default=0.0)

    @property
    def segment_count(self) -> int:
        return sum(max(0, len(t.waypoints) - 1) for t in self.uavs.values())

    def to_json(self) -> dict:
        return {
            "format": "crf-plan/1",
            "mission": self.mission,
            "scene": self.scene,
            "duration_s": r3(self.duration_s),
            "hashes": dict(sorted(self.hashes.items())),
            "uavs": {k: self.uavs[k].to_json() for k in sorted(self.uavs)},
            "tasks": {k: self.tasks[k].to_json() for k in sorted(self.tasks)},
            "notes": list(self.notes),
        }

    def dumps(self) -> str:
        return json.dumps(self.to_json(), indent=1, sort_keys=False) + "\n"

    def digest(self) -> str:
        """sha256 of the serialised plan: what the operator confirms."""
        return "sha256:" + hashlib.sha256(self.dumps().encode()).hexdigest()

    @classmethod
    def from_json(cls, d: Any) -> Plan:
        """A plan from its crf-plan/1 JSON form. Checks shape and types (unknown fields are
        allowed: the format may grow); raises PlanFormatError naming the first bad field."""
        d = _obj(d, "plan")
        if d.get("format") != "crf-plan/1":
            raise PlanFormatError("format", "'crf-plan/1'", d.get("format"))
        uavs_j = _obj(d.get("uavs"), "uavs")
        if not uavs_j:
            raise PlanFormatError("uavs", "at least one UAV", uavs_j)
        uavs = {}
        for uid, v in uavs_j.items():
            if not UAV_ID_RE.match(uid):
                raise PlanFormatError(f"uavs.{_show(uid)}", "a UAV id (letters, digits, _)", uid)
            where = f"uavs.{uid}"
            v = _obj(v, where)
            wps = _list(v.get("waypoints"), f"{where}.waypoints")
            if not wps:
                raise PlanFormatError(f"{where}.waypoints", "at least one waypoint", wps)
            track = tuple(
                Waypoint.from_json(w, where=f"{where}.waypoints[{i}]") for i, w in enumerate(wps)
            )
            uavs[uid] = UavTrack(uid, _opt_str(v.get("role", ""), f"{where}.role") or "", track)
        tasks = {}
        for name, v in _obj(d.get("tasks", {}), "tasks").items():
            v = _obj(v, f"tasks.{name}")
            tasks[name] = TaskWindow(
                name,
                _str(v.get("uav"), f"tasks.{name}.uav"),
                _num(v.get("start_s"), f"tasks.{name}.start_s"),
                _num(v.get("end_s"), f"tasks.{name}.end_s"),
            )
        hashes = {k: _str(h, f"hashes.{k}") for k, h in _obj(d.get("hashes", {}), "hashes").items()}
        notes = tuple(
            _str(n, f"notes[{i}]") for i, n in enumerate(_list(d.get("notes", []), "notes"))
        )
        return cls(
            _str(d.get("mission"), "mission"), _str(d.get("scene"), "scene"), uavs, tasks,
            hashes, notes,
        )  # fmt: skip


# -- reading the JSON form: one typed error that names the field -------------------------------

UAV_ID_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]{0,63}\Z")  # the language's identifiers, bounded


class PlanFormatError(ValueError):
    """A plan document of the wrong shape: `path` is the field (`uavs.UAV1.waypoints[3].t_s`)."""

    def __init__(self, path: str, expected: str, got: Any) -> None:
        self.path = path
        super().__init__(f"{path}: expected {expected}, got {_show(got)}")


def _show(x: Any) -> str:
    """A short JSON rendering of a bad value, for the message."""
    kind = {dict: "an object", list: "a list"}.get(type(x))
    if kind:
        return kind
    try:
        text = json.dumps(x, allow_nan=False)
    except (TypeError, ValueError):
        text = repr(x)
    return text if len(text) <= 40 else text[:37] + "..."


def _obj(x: Any, path: str) -> dict:
    if not isinstance(x, dict):
        raise PlanFormatError(path, "an object", x if x is not None else "nothing")
    return x


def _list(x: Any, path: str) -> list:
    if not isinstance(x, list):
        raise PlanFormatError(path, "a list", x if x is not None else "nothing")
    return x


def _num(x: Any, path: str) -> float:
    """A finite JSON number (bool is not one; huge integers and NaN are refused)."""
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise PlanFormatError(path, "a number", x if x is not None else "nothing")
    try:
        v = float(x)
    except OverflowError:
        v = math.inf
    if not math.isfinite(v):
        raise PlanFormatError(
            path, "a finite number", "a number too large" if isinstance(x, int) else x
        )
    return v


def _int(x: Any, path: str) -> int:
    if isinstance(x, bool) or not isinstance(x, int) or not 0 <= x < 2**31:
        raise PlanFormatError(path, "a line or column number", x)
    return x


def _str(x: Any, path: str) -> str:
    if not isinstance(x, str):
        raise PlanFormatError(path, "a string", x if x is not None else "nothing")
    return x


def _opt_str(x: Any, path: str) -> str | None:
    return None if x is None else _str(x, path)


def _bool(x: Any, path: str) -> bool:
    if not isinstance(x, bool):
        raise PlanFormatError(path, "true or false", x)
    return x


def _vec3(x: Any, path: str) -> tuple[float, float, float]:
    if not isinstance(x, list) or len(x) != 3:
        raise PlanFormatError(path, "a list of 3 numbers", x if x is not None else "nothing")
    return (_num(x[0], f"{path}[0]"), _num(x[1], f"{path}[1]"), _num(x[2], f"{path}[2]"))


def sha256_text(text: str) -> str:
    return "sha256:" + hashlib.sha256(text.encode()).hexdigest()
