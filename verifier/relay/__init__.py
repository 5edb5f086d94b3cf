"""Relay tracks: a follower candidate, else z3 over linear real arithmetic; every track
re-verified exactly.

Entry point: `synthesise_track(...)` (verifier.relay.synthesis)."""
