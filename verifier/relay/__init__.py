"""Relay tracks: a follower candidate, else z3 over linear real arithmetic; every track
re-verified exactly.

Entry point: `synthesise_track(request)` (verifier.relay.synthesis), `request` a
`RelayRequest` (verifier.relay.request) that the lowering builds (Flight.relay_request)."""
