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


def relay_end(track: UavTrack, task: str) -> float:
    """When the relay action of `task` ends in this track (-inf: it has none)."""
    wps = track.waypoints
    ks = [k for k in range(len(wps) - 1) if wps[k].action == "relay" and wps[k].task == task]
    return wps[ks[-1] + 1].t_s if ks else -math.inf


def task_windows(plan: Plan, tracks: dict[str, list[Waypoint]]) -> dict[str, TaskWindow]:
    """Task windows read off the refined tracks (first segment of the task to its end)."""
    out = {}
    for name, win in plan.tasks.items():
        wps = tracks.get(win.uav, [])
        ks = [k for k, w in enumerate(wps[:-1]) if w.task == name]
        if ks:
            out[name] = replace(win, start_s=wps[ks[0]].t_s, end_s=wps[ks[-1] + 1].t_s)
        else:
            out[name] = win
    return out
