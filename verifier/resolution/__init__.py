"""Resolution: names, units, roles, payloads and regions of a parsed program checked against the
knowledge base and the scene, and its constraints merged with the KB's rules into `Rules`.

Entry point: `resolve(program, scene, kb) -> Resolved` (verifier.resolution.resolve)."""
