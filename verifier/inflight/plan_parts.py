"""In-flight refinement, small readings of a plan and a scene: the scene as known now, the
plan's mapping altitudes, when a relay action ends, and task windows read off refined tracks."""

from __future__ import annotations

import math
from dataclasses import replace

from verifier.plan import Plan, TaskWindow, UavTrack, Waypoint


def scene_as_known(scene, discovered: dict):
    """The scene with the obstacles mapping discovered marked known."""
    obstacles = tuple(replace(o, known=True) if o.id in discovered else o for o in scene.obstacles)
    return replace(scene, obstacles=obstacles)


def mapping_altitudes(plan: Plan) -> tuple[float, ...]:
    """The altitudes the plan maps at (scene-camera scans)."""
    return tuple(sorted({w.p[2] for t in plan.uavs.values() for w in t.waypoints[:-1]
                         if w.sensor == "scene" and w.action == "scan"}))  # fmt: skip


def mapping_uavs(plan: Plan) -> set[str]:
    """The UAVs whose tracks map (scene-camera scans)."""
    return {u for u, t in plan.uavs.items()
            if any(w.sensor == "scene" and w.action == "scan" for w in t.waypoints[:-1])}  # fmt: skip


def relay_end(track: UavTrack, task: str) -> float:
    """When the relay action of `task` ends in this track (-inf: it has none)."""
    wps = track.waypoints
    ks = [k for k in range(len(wps) - 1) if wps[k].action == "relay" and wps[k].task == task]
    return wps[ks[-1] + 1].t_s if ks else -math.inf


def track_window(wps, name: str, uav: str) -> TaskWindow | None:
    """The window of task `name` read off a track: its first segment's start to its last
    segment's end (None: the track flies no segment of it)."""
    ks = [k for k, w in enumerate(wps[:-1]) if w.task == name]
    return TaskWindow(name, uav, wps[ks[0]].t_s, wps[ks[-1] + 1].t_s) if ks else None


def task_windows(plan: Plan, tracks: dict[str, list[Waypoint]]) -> dict[str, TaskWindow]:
    """Task windows read off the refined tracks (first segment of the task to its end)."""
    out = {}
    for name, win in plan.tasks.items():
        read = track_window(tracks.get(win.uav, []), name, win.uav)
        out[name] = win if read is None else replace(win, start_s=read.start_s, end_s=read.end_s)
    return out
