"""In-flight refinement, keeping UAVs in step: a detour delays one UAV's later pieces and not its
partners', so two searchers whose mirrored lanes the plan kept apart, or two UAVs one relay
serves, drift out of step. When the refined plan then fails on the separation of two UAVs
(CRF-E302) or a relay track cannot keep the UAVs it serves (no relay position at some time),
the UAV that is less delayed there holds, at rest, before the motion piece it flies then, for
the difference: from there on the two fly as the confirmed plan had them, shifted alike.

A hold is a hover between two motion pieces, which the lowering flies rest to rest, so nothing
else is re-timed; the refined plan is checked whole again (`verifier.checks.run.check`): a hold
that does not help is found, never assumed."""

from __future__ import annotations

from dataclasses import dataclass, replace

from verifier.inflight.path import Piece, RefineError

HOLD_NOTE = "held to stay in step"
MIN_HOLD_S = 0.05  # a smaller difference in delay is not what broke the plan
MAX_HOLD_S = 120.0  # the most one UAV may be held in one refinement, all holds together


class RelayGapError(RefineError):
    """No relay track was found that keeps every UAV the relay serves around `window_s`: no
    relay position there (the solver's static check), or where its follower first failed. The
    refiner may hold the UAVs that are ahead there, then try again."""

    def __init__(self, message: str, relay: str, served: tuple[str, ...], window_s) -> None:
        super().__init__(message)
        self.relay, self.served, self.window_s = relay, served, tuple(window_s)


@dataclass(frozen=True)
class Placed:
    """A motion piece as the scheduler placed it: its new start and end, and its old ones."""

    new_t0: float
    new_t1: float
    old_t0: float
    old_t1: float
    grown_s: float = 0.0  # how much longer it flies than in the confirmed plan (re-routed)

    @property
    def delay_s(self) -> float:
        return self.new_t0 - self.old_t0

    @property
    def end_delay_s(self) -> float:
        """How late it ends against the confirmed plan."""
        return self.delay_s + self.grown_s


def insert_holds(pieces: list[Piece], holds: dict[float, float], t_now: float) -> list[str]:
    """Hovers of holds[old_t0] seconds before the motion pieces that start at old_t0 (never
    before the piece in progress now); what was held, for the changes."""
    out, notes = [], []
    for k, piece in enumerate(pieces):
        hold = next((s for t0, s in holds.items() if abs(t0 - piece.old_t0) < 1e-6), 0.0)
        if hold > 0.0 and k > 0 and not piece.hover and piece.old_t0 > t_now + 1e-6:
            at = piece.wps[0].p
            head = replace(piece.head, t_s=piece.old_t0, p=at)
            out.append(Piece([head], at, piece.old_t0 + hold, True, True, [HOLD_NOTE]))
            notes.append(f"holds {hold:.1f} s before its leg from t={piece.old_t0:.1f} s")
        out.append(piece)
    pieces[:] = out
    return notes


def _latest(placed: list[Placed], t_s: float, t_now: float) -> Placed | None:
    """The last motion piece placed to start at or before t_s (after now), else the first one
    starting after it."""
    ahead = [p for p in placed if p.new_t0 > t_now + 1e-6]
    before = [p for p in ahead if p.new_t0 <= t_s]
    return before[-1] if before else (ahead[0] if ahead else None)


def _delay(placed: list[Placed], t_s: float, t_now: float) -> float | None:
    """How late the UAV is around t_s: flying a piece then, the later of its start and its end
    (a re-routed piece is longer); hovering after it, also at the start of the next piece. A
    hover the scheduler lengthened delays only what follows it: a mapper that flies its row on
    time and then waits longer for its detoured searcher is not late while it flies that row."""
    p = _latest(placed, t_s, t_now)
    if p is None:
        return None
    k = placed.index(p)
    late = max(p.delay_s, p.end_delay_s)
    if p.new_t1 >= t_s or k + 1 == len(placed):
        return late
    return max(late, placed[k + 1].delay_s)


def hold_in_step(
    uavs, t_s: float, placed: dict[str, list[Placed]], holds: dict, t_now: float
) -> list[str]:
    """Hold every UAV of `uavs` less delayed at t_s than the most delayed one by the
    difference, before the motion piece it flies then. The UAVs given new holds (none: the
    holds cannot help here)."""
    delays = {u: _delay(placed[u], t_s, t_now) for u in uavs if u in placed}
    delays = {u: d for u, d in delays.items() if d is not None}
    if len(delays) < 2:
        return []
    most = max(delays.values())
    held = []
    for u, d in sorted(delays.items()):
        need = most - d
        piece = _latest(placed[u], t_s, t_now)
        mine = holds.get(u, {})
        if need < MIN_HOLD_S or piece is None or sum(mine.values()) + need > MAX_HOLD_S:
            continue
        holds[u] = mine
        mine[piece.old_t0] = mine.get(piece.old_t0, 0.0) + round(need, 3)
        held.append(u)
    return held


def separation_pairs(report, uavs) -> list[tuple[tuple[str, ...], float]]:
    """The CRF-E302 findings between two of `uavs`: ((a, b), worst time), earliest first."""
    out = []
    for d in report.diagnostics:
        cex = d.counterexample
        if d.code != "CRF-E302" or cex is None or not cex.positions:
            continue
        pair = tuple(sorted(cex.positions))
        if len(pair) == 2 and all(u in uavs for u in pair):
            out.append((pair, float(cex.t_s)))
    return sorted(out, key=lambda x: x[1])
