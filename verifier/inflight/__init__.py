"""In flight: the confirmed plan refined around what became known (revealed obstacles, announced
wind zones), and a new program lowered from the state of a flight; both re-checked at `now_s`.

Entry points: `make_refiner(...)` (verifier.inflight.refine) and `lower_continuation(...)`
(verifier.inflight.continuation). Modules: `path` (pieces, conflicts), `reroute`, `retime`,
`schedule` (pieces placed again), `known` (the FlightScheduler of a flight lowered in flight).
"""
