"""Lowering: a resolved program to a timed, flyable `Plan`, task by task and action by action
(scan patterns and their turns, routes, relay tracks, time parameterisation).

Entry point: `lower(resolved, scene, kb) -> LowerResult` (verifier.lowering.lower). Modules:
`flight` (one UAV's actions, one method per action kind by table), `scheduling` (what a flight
may ask: the FlightScheduler protocol), `context` (what the flights share), `patterns`, `rings`,
`scan_candidate`, `scan_turns` (scans), `kinematics`, `flyability` (timing and its check)."""
