"""The FlightScheduler of a flight lowered again in flight (a refined relay's actions after
`relay`, a continuation's tasks): it answers from the tracks known at that point and raises
RefineError, naming what is missing, where the answer needs a track not made yet or another
task's time."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence

from verifier.inflight.path import RefineError
from verifier.lowering.flight import landed_s
from verifier.plan import UavTrack, Waypoint
from verifier.resolution.resolved import RCondition


class InFlightScheduler:
    """Answers from `tracks` (uav -> waypoints, as made so far; read as it grows) among `uavs`
    (every UAV of the scene)."""

    def __init__(self, tracks: Mapping[str, Sequence[Waypoint]], uavs: Iterable[str]) -> None:
        self.tracks, self.uavs = tracks, tuple(uavs)

    def condition_time(self, cond: RCondition | None) -> float | None:
        """A condition on the mission time, or on a task being done whose track is known (its
        last segment's end); any other condition raises RefineError."""
        if cond is None:
            return 0.0
        t = 0.0
        for atom in cond.atoms:
            if atom[0] == "time":
                t = max(t, float(atom[1]))
            elif atom[0] == "done" and (end := self._task_end(atom[1])) is not None:
                t = max(t, end)
            else:
                raise RefineError(f"an action waits until task `{atom[1]}` is {atom[0]}; "
                                  "conditions on other tasks are not lowered in flight")  # fmt: skip
        return t

    def _task_end(self, name: str) -> float | None:
        """When the task's last segment ends in the tracks known (None: no track flies it)."""
        for wps in self.tracks.values():
            ks = [k for k in range(len(wps) - 1) if wps[k].task == name]
            if ks:
                return wps[ks[-1] + 1].t_s
        return None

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
