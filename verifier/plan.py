"""The compiled plan: per-UAV timed trajectories, task windows, and its stable JSON form (crf-plan/1)."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Any

from dsl.span import Span

SENSORS = ("off", "scene", "infrared")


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
            out["span"] = {"line": self.span.line, "column": self.span.column,
                           "end_line": self.span.end_line, "end_column": self.span.end_column}
        return out

    @classmethod
    def from_json(cls, d: dict, file: str = "<plan>") -> Waypoint:
        span = None
        if d.get("span"):
            s = d["span"]
            span = Span(s["line"], s["column"], s.get("end_line", s["line"]),
                        s.get("end_column", s["column"] + 1), file)
        p = d["p"]
        return cls(float(d["t_s"]), (float(p[0]), float(p[1]), float(p[2])),
                   d.get("sensor", "off"), d.get("task"), bool(d.get("provisional", False)),
                   span, d.get("action"))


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
    def from_json(cls, d: dict) -> Plan:
        if d.get("format") != "crf-plan/1":
            raise ValueError(f"format: expected 'crf-plan/1', got {d.get('format')!r}")
        uavs = {
            k: UavTrack(k, v.get("role", ""), tuple(Waypoint.from_json(w) for w in v["waypoints"]))
            for k, v in d["uavs"].items()
        }
        tasks = {
            k: TaskWindow(k, v["uav"], float(v["start_s"]), float(v["end_s"]))
            for k, v in d.get("tasks", {}).items()
        }
        return cls(d["mission"], d["scene"], uavs, tasks, dict(d.get("hashes", {})),
                   tuple(d.get("notes", ())))


def sha256_text(text: str) -> str:
    return "sha256:" + hashlib.sha256(text.encode()).hexdigest()
