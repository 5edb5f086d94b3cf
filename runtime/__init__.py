"""The runtime: fly a verified plan in MuJoCo (sensors, wind, monitor, failsafes) and report."""

from runtime.flight import RefineEvent, SimResult, WorldKnowledge, simulate
from runtime.gate import PlanRejected, Verification
from runtime.output import write_outputs
from runtime.replan import ProgramChange

__all__ = [
    "PlanRejected",
    "ProgramChange",
    "RefineEvent",
    "SimResult",
    "Verification",
    "WorldKnowledge",
    "simulate",
    "write_outputs",
]
