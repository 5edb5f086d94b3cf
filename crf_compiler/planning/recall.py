"""Run-time re-planning with a new program: when the confirmed program cannot be refined around
what became known (a wind zone where a UAV must go, a relay that can no longer keep up), the
planner's answer from the current state is to bring every airborne UAV home under the relay's
cover, keeping the program's rules; its objectives are given up, and say so.

make_program_replanner(...) fills the runtime's `new_program` hook; `auto_approve` is the
logged policy of unattended runs (simulation, benchmarks) standing in for the operator.
"""

from __future__ import annotations

import logging

from dsl import ast as A
from dsl import parse
from runtime.gate import Verification
from runtime.replan import ProgramChange
from verifier.inflight.continuation import AIRBORNE_M, ContinuationError, lower_continuation

log = logging.getLogger(__name__)
AUTO_APPROVE = "auto-approve policy (unattended run)"


def recall_program(program_text: str, airborne: set[str], filename: str = "mission.crf") -> str:
    """The recall program for `program_text`: its fleet and constraints (without the cover
    objectives, which a recall gives up), a `return` for each airborne UAV, and for an
    airborne relay `relay` of those UAVs at its altitude, then `return`."""
    parsed = parse(program_text, filename)
    if parsed.program is None:
        raise ValueError(f"{filename}: the program does not parse")
    prog, lines = parsed.program, program_text.splitlines()
    out = [f'mission "{prog.name}-recall"', ""]
    for item in prog.items:
        if isinstance(item, A.FleetBlock):
            out += lines[item.span.line - 1 : item.span.end_line] + [""]
        elif isinstance(item, A.ConstraintsBlock):
            skip = {ln for c in item.constraints if isinstance(c, A.CoverConstraint)
                    for ln in range(c.span.line, c.span.end_line + 1)}  # fmt: skip
            block = range(item.span.line, item.span.end_line + 1)
            out += [lines[n - 1] for n in block if n not in skip] + [""]
    relays = {b.uav.text for b in prog.bindings if b.role.text == "relay"}
    field = sorted(u for u in airborne if u not in relays)
    altitude = {t.uav.text: a.altitude for t in prog.tasks for a in t.actions
                if isinstance(a, A.Relay)}  # fmt: skip
    for u in field:
        out += [f"task recall_{u.lower()} by {u} {{", "  return", "}", ""]
    links = [(c.a.text, c.b.text) for item in prog.items if isinstance(item, A.ConstraintsBlock)
             for c in item.constraints if isinstance(c, A.LinkConstraint)]  # fmt: skip
    for r in sorted(relays & airborne):
        out += [f"task recall_{r.lower()} by {r} {{"]
        served = _linked(field, r, links)
        if served:
            alt = altitude.get(r)
            alt_text = f"{alt.value:g} {alt.unit}" if alt is not None else "110 m"
            out += [f"  relay {', '.join(served)} altitude {alt_text}"]
        out += ["  return", "}", ""]
    return "\n".join(out)


def _linked(field: list[str], relay: str, links: list[tuple[str, str]]) -> list[str]:
    """The field UAVs the relay serves: those the program links to it (with several relays,
    each keeps its own team: nine scene 15's UAV3 cannot also reach UAV5, 565 m away, whose link
    is to UAV6); every one when no link names the relay."""
    mine = {a if b == relay else b for a, b in links if relay in (a, b)}
    return [u for u in field if u in mine] if mine else list(field)


def make_program_replanner(program_text: str, scene, kb, filename: str = "mission.crf"):
    """The runtime's new_program hook: the recall program from the state at the event, lowered
    from there and verified; None (and the reason logged) when it does not verify."""

    def new_program(event, knowledge) -> ProgramChange | None:
        up = {u for u, p in knowledge.positions.items() if p[2] > AIRBORNE_M}
        text = recall_program(program_text, up, filename)
        name = filename.rsplit(".", 1)[0] + "-recall.crf"
        try:
            cont = lower_continuation(text, name, scene, kb, knowledge)
        except ContinuationError as exc:
            log.warning("no new program at t=%.1f s: %s", knowledge.t_s, exc)
            return None
        if cont.report.verdict != "valid":
            errs = "; ".join(f"{d.code} {d.message}" for d in cont.report.errors[:2])
            log.warning("the recall program at t=%.1f s is %s: %s", knowledge.t_s,
                        cont.report.verdict, errs)  # fmt: skip
            return None
        summary = (f"{event.kind} at t={knowledge.t_s:.1f} s and no refinement of the confirmed "
                   f"program: bring {', '.join(sorted(up))} home under the relay's cover "
                   "(the objectives are given up)")  # fmt: skip
        ver = Verification("valid", cont.plan.digest(), cont.rules)
        return ProgramChange(text, cont.plan, ver, summary)

    return new_program


def auto_approve(change: ProgramChange) -> tuple[bool, str]:
    """The operator's stand-in in unattended runs: approve, and say so in the log and trace."""
    log.info("auto-approved a new program %s: %s", change.program_digest, change.summary)
    return True, AUTO_APPROVE
