"""Routes at a fixed altitude around obstacles and avoided regions: the straight line, else the
deterministic corner graph, else OMPL; every edge certified by the exact checker.

Entry point: `route(...)` (verifier.routing.router)."""
