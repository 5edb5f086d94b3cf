"""In-flight refinement, timing: place every UAV's future pieces again after some were re-timed.
Motion pieces keep their durations; a hover that waits for a condition (a task's `after`,
`hold until`, `station`) ends when the condition now holds, so a delay propagates to the tasks
that wait on the delayed ones (the waiting UAV simply waits longer). A `covered` condition is
evaluated again on the refined track of the task it names (`covered`, the lowering's own
coverage time) when it can be; else its old time moves by that task's delay."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from verifier.inflight.in_step import HOLD_NOTE, Placed
from verifier.inflight.path import Piece, RefineError
from verifier.plan import Plan, Waypoint
from verifier.resolution.resolved import RCondition, Resolved


@dataclass
class Future:
    """One UAV's track split at t_now: the flown past and the pieces still to fly."""

    uav: str
    past: list[Waypoint]
    pieces: list[Piece]
    last: Waypoint  # the track's final waypoint (its attributes end the new track)
    out: list[Waypoint] = field(default_factory=list)
    index: int = 0
    t_s: float = 0.0

    @property
    def done(self) -> bool:
        return self.index >= len(self.pieces)


class Scheduler:
    """Places the pieces of every UAV in `futures`, in dependency order, from t_now."""

    def __init__(
        self, resolved: Resolved, plan: Plan, t_now: float, futures: dict, covered=None
    ) -> None:
        self.plan, self.t_now, self.futures = plan, t_now, futures
        self.covered = covered  # (waypoints, window, task, region, fraction) -> time or None
        self.tasks = {t.name: t for t in resolved.tasks}
        self.actions = {a.span: a for t in resolved.tasks for a in t.actions}
        self.new_end: dict[str, float] = {}
        self.placed: dict[str, list[Placed]] = {u: [] for u in futures}  # motion pieces, in order
        self.last_piece = {}  # task -> (uav, index of its last piece)
        for u, f in futures.items():
            for i, p in enumerate(f.pieces):
                if p.head.task is not None:
                    self.last_piece[p.head.task] = (u, i)

    def run(self) -> dict[str, list[Waypoint]]:
        """New waypoints per UAV (past included)."""
        for f in self.futures.values():
            f.out, f.t_s = list(f.past[:-1]), self.t_now
        while not all(f.done for f in self.futures.values()):
            progress = False
            for f in self.futures.values():
                while not f.done:
                    end = self._hover_end(f) if f.pieces[f.index].hover else f.t_s
                    if end is None:
                        break
                    self._place(f, end)
                    progress = True
            if not progress:
                waiting = [f.uav for f in self.futures.values() if not f.done]
                raise RefineError(f"the refined tasks of {', '.join(waiting)} wait on each other")
        out = {}
        for u, f in self.futures.items():
            if not f.pieces:  # nothing left to fly
                out[u] = list(f.past)
                continue
            f.out.append(replace(f.last, t_s=round(f.t_s, 3), p=f.pieces[-1].end_p))
            out[u] = f.out
        return out

    def _place(self, f: Future, hover_end: float) -> None:
        piece = f.pieces[f.index]
        t0 = f.t_s
        if piece.hover:
            if hover_end > t0 + 1e-6:
                f.out.append(replace(piece.head, t_s=round(t0, 3)))
                f.t_s = round(hover_end, 3)
        else:
            off = t0 - piece.old_t0
            f.out += [replace(w, t_s=round(w.t_s + off, 3)) for w in piece.wps]
            f.t_s = round(piece.old_t1 + off, 3)
            self.placed[f.uav].append(Placed(t0, f.t_s, piece.old_t0, piece.old_t1, piece.grown_s))
        task = piece.head.task
        if task is not None and self.last_piece.get(task) == (f.uav, f.index):
            self.new_end[task] = f.t_s
        f.index += 1

    # -- hovers ---------------------------------------------------------------------------------
    def _hover_end(self, f: Future) -> float | None:
        """When the hover at f's current piece ends now; None while what it waits on is not
        placed yet."""
        piece = f.pieces[f.index]
        head, keep = piece.head, f.t_s + piece.duration_s
        if HOLD_NOTE in piece.notes:  # a hold keeps its length, whatever its leg's action
            return keep
        if head.task is None and head.action == "wait":
            nxt = next((p.head.task for p in f.pieces[f.index + 1 :] if p.head.task), None)
            task = self.tasks.get(nxt) if nxt else None
            if task is None or task.after is None:
                return keep
            return self._until(task.after, piece, f.t_s)
        action = self.actions.get(head.span)
        if action is None or head.action not in ("hold", "station"):
            return keep
        if action.until is not None:
            return self._until(action.until, piece, f.t_s)
        if head.action == "station":
            return self._others_landed(f)
        return keep

    def _until(self, cond: RCondition, piece: Piece, t0: float) -> float | None:
        t = -math.inf
        for atom in cond.atoms:
            if atom[0] == "time":
                t = max(t, float(atom[1]))
                continue
            end = self._task_end(atom[1])
            if end is None:
                return None
            if atom[0] == "done":
                t = max(t, end)
            else:
                t = max(t, self._covered_s(atom, piece, end))
        return max(t0, t)

    def _covered_s(self, atom: tuple, piece: Piece, end: float) -> float:
        """When a `covered` atom holds now: on the refined track of its task when that covers
        it, else the old time it held moved by the task's delay."""
        name, region, frac = atom[1], atom[2], atom[3]
        win = self.plan.tasks.get(name)
        f = self.futures.get(win.uav) if win is not None else None
        if self.covered is not None and f is not None and f.out and f.index > 0:
            # the task's last segment ends where its UAV is now: close it
            wps = [*f.out, replace(f.out[-1], t_s=f.t_s, p=f.pieces[f.index - 1].end_p)]
            t = self.covered(wps, win, name, region, frac)
            if t is not None:
                return t
        old = win.end_s if win is not None else end
        return piece.old_t1 + end - old

    def _task_end(self, name: str) -> float | None:
        if name in self.new_end:
            return self.new_end[name]
        if name in self.last_piece:
            return None  # still to be placed
        win = self.plan.tasks.get(name)
        if win is None:
            raise RefineError(f"task `{name}` has no window in the plan")
        uav = self.tasks[name].uav if name in self.tasks else win.uav
        if uav not in self.futures and win.end_s > self.t_now:
            raise RefineError(f"a refined task waits on `{name}`, whose track is re-synthesised")
        return win.end_s

    def _others_landed(self, f: Future) -> float | None:
        others = [g for g in self.futures.values() if g is not f]
        if not all(g.done for g in others):
            return None
        return max([f.t_s] + [g.t_s for g in others])
