"""What a Flight may ask of whoever schedules it, and nothing more: when a condition holds, when
the UAVs a relay serves or every other UAV have landed, and a served UAV's track. The lowering
(verifier.lowering.lower) answers from the whole schedule; a flight re-lowered in flight answers
from the tracks known then (verifier.inflight.known.InFlightScheduler)."""

from __future__ import annotations

from typing import Protocol

from verifier.plan import UavTrack
from verifier.resolution.resolved import RCondition


class FlightScheduler(Protocol):
    def condition_time(self, cond: RCondition | None) -> float | None:
        """When the condition first holds (None: never)."""
        ...

    def served_end_s(self, served: tuple[str, ...]) -> float:
        """When the last of these UAVs has landed (a `relay` without `until`)."""
        ...

    def others_end_s(self, uav: str) -> float:
        """When the last UAV other than `uav` has landed (a `station` without `until`)."""
        ...

    def track(self, uav: str) -> UavTrack:
        """The track of `uav` as lowered so far (a relay's served UAV)."""
        ...
