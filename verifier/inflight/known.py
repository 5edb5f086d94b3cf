"""The FlightScheduler of a flight lowered again in flight (a refined relay's actions after
`relay`, a continuation's tasks): it answers from the tracks known at that point and raises
RefineError, naming what is missing, where the answer needs a track not made yet or another
task's time. Given the lowering's FlightContext it answers `covered` as the lowering does
(FlightContext.covered_time), on the known track of the task named."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from types import SimpleNamespace

from verifier.inflight.path import RefineError
from verifier.inflight.plan_parts import track_window
from verifier.lowering.flight import landed_s
from verifier.plan import UavTrack, Waypoint
from verifier.resolution.resolved import RCondition


class InFlightScheduler:
    """Answers from `tracks` (uav -> waypoints, as made so far; read as it grows) among `uavs`
    (every UAV of the scene); `ctx` (the lowering's FlightContext), when given, answers
    `covered` conditions, else they raise RefineError."""

    def __init__(self, tracks: Mapping[str, Sequence[Waypoint]], uavs: Iterable[str],
                 ctx=None) -> None:  # fmt: skip
        self.tracks, self.uavs, self.ctx = tracks, tuple(uavs), ctx

    def condition_time(self, cond: RCondition | None) -> float | None:
        """A condition on the mission time, on a task being done whose track is known (its
        last segment's end), or (with a ctx) on a task's coverage on its known track; any
        other condition raises RefineError."""
        if cond is None:
            return 0.0
        t = 0.0
        for atom in cond.atoms:
            if atom[0] == "time":
                t = max(t, float(atom[1]))
            elif atom[0] == "done" and (end := self._task_end(atom[1])) is not None:
                t = max(t, end)
            elif atom[0] == "covered" and self.ctx is not None:
                t = max(t, self._covered_s(atom))
            else:
                raise RefineError(f"an action waits until task `{atom[1]}` is {atom[0]}; "
                                  "conditions on other tasks are not lowered in flight")  # fmt: skip
        return t

    def _task_end(self, name: str) -> float | None:
        """When the task's last segment ends in the tracks known (None: no track flies it)."""
        for uav, wps in self.tracks.items():
            if (window := track_window(wps, name, uav)) is not None:
                return window.end_s
        return None

    def _covered_s(self, atom: tuple) -> float:
        """When the task's known track first covers the fraction of the region, as the lowering
        computes it (its window: the task's first segment to its last segment's end)."""
        _, name, region, frac, _label = atom
        what = f"an action waits until task `{name}` covers {frac:.0%} of its region"
        uav = next((t.uav for t in self.ctx.resolved.tasks if t.name == name), None)
        if uav is None:
            raise RefineError(f"{what}, a task of no UAV")
        # the track of the task waited on is made first (a relay after the others): else named
        wps = self._known(uav, f"{what}, flown by")
        window = track_window(wps, name, uav)
        if window is None:
            raise RefineError(f"{what}, which {uav}'s track as made does not fly")
        t = self.ctx.covered_time({uav: SimpleNamespace(waypoints=wps)}, window, name, region,
                                  frac)  # fmt: skip
        if t is None:
            raise RefineError(f"{what}, which {uav}'s track as made never covers")
        return t

    def served_end_s(self, served: tuple[str, ...]) -> float:
        return max((landed_s(self._known(u, "a relay serves")) for u in served
                    if u in self.uavs), default=0.0)  # fmt: skip

    def others_end_s(self, uav: str) -> float:
        return max((landed_s(self._known(u, "a station waits for")) for u in self.uavs
                    if u != uav), default=0.0)  # fmt: skip

    def track(self, uav: str) -> UavTrack:
        return UavTrack(uav, "", tuple(self._known(uav, "a relay serves")))

    def _known(self, uav: str, who: str) -> Sequence[Waypoint]:
        if uav not in self.tracks:
            raise RefineError(f"{who} {uav}, whose track is not made yet at this point")
        return self.tracks[uav]
