"""Planning (Algorithm 1): the backend seam, the task tree, the tactics planner, program emission."""

from crf_compiler.planning.backend import Alternative, Grounder, PlanAttempt, PlannerBackend

__all__ = ["Alternative", "Grounder", "PlanAttempt", "PlannerBackend"]
