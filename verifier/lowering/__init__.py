"""Lowering: a resolved program to a timed, flyable `Plan`, task by task and action by action
(scan patterns and their turns, routes, relay tracks, time parameterisation).

Entry point: `lower(resolved, scene, kb) -> LowerResult` (verifier.lowering.lower)."""
