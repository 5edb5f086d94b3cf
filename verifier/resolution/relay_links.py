"""Rule 3 with several relays: one rule per field UAV, met by any airborne relay of the mission
within the limit. A pairwise link the program states from that UAV to one of its relays with a
bound as strict implies it (the KB's rule is then dropped, as a tightened rule is); one with a
looser bound is CRF-W603, and both rules hold. The `relay` actions' lists are kept as well:
they say which relay follows which UAV's detours (the timing check's allowance)."""

from __future__ import annotations

import dataclasses

from dsl import ast as A
from dsl.diagnostics import Diagnostic
from verifier.resolution.rules import ANY_RELAY, LinkRule, Rules


def any_relay_text(uav: str, relays: tuple[str, ...], limit_m: float) -> str:
    """The KB's rule 3 for `uav` with several relays, as messages quote it."""
    return f"link {uav} -- any relay ({', '.join(relays)}) <= {limit_m:g} m"


def relay_serves(program: A.Program) -> tuple[tuple[str, str], ...]:
    """(relay, UAV) for every UAV a `relay` action of the program lists, sorted, once each."""
    pairs = {
        (t.uav.text, n.text)
        for t in program.tasks
        for a in t.actions
        if isinstance(a, A.Relay)
        for n in a.served
    }
    return tuple(sorted(pairs))


def settle(rules: Rules, program: A.Program) -> tuple[Rules, list[Diagnostic]]:
    """The rules with every any-relay rule that a stated pairwise link implies dropped, the
    `relay` actions' lists recorded; CRF-W603 for a stated link to a relay looser than it."""
    links = list(rules.links)
    drop: set[int] = set()
    warnings: list[Diagnostic] = []
    for i, rule in enumerate(links):
        if rule.b != ANY_RELAY:
            continue
        stated = [r for r in links if r.a == rule.a and r.b in rule.any_of and r.span is not None]
        if any(r.max_m <= rule.max_m for r in stated):
            drop.add(i)  # the stated link is at least as strict: it says the same, at its line
            continue
        warnings += [_looser(r, rule) for r in stated]
    kept = tuple(r for i, r in enumerate(links) if i not in drop)
    settled = dataclasses.replace(rules, links=kept, relay_serves=relay_serves(program))
    return settled, warnings


def _looser(stated: LinkRule, rule: LinkRule) -> Diagnostic:
    own = f"link {stated.a} -- {stated.b} <= {stated.max_m:g} m"
    kb = any_relay_text(rule.a, rule.any_of, rule.max_m)
    return Diagnostic(
        "CRF-W603",
        f"{own} is looser than the knowledge base's ({kb}); the knowledge base's rule holds too",
        stated.span,
        hint="drop the rule or tighten it",
    )
