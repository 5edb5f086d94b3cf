"""In-flight refinement, waits the lowering made 0 s long: a `hold until` whose condition
already held when the UAV got there, or a task's `after` already met when it could start,
leaves no hover in the track. The scheduler can only lengthen a hover it is given, so a
detour that delays what the condition waits on (a searcher's lane) left the waiting UAV (its
mapper) flying on as lowered, out of step. Here such waits get back a hover of no length
where the program puts them, for the scheduler to end when the condition holds now.

A hover of no length adds nothing to the track unless the scheduler lengthens it; the refined
plan is checked whole as ever."""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

from verifier.inflight.path import Piece


def restore_zero_waits(pieces: list[Piece], tasks, uav: str, t_now: float) -> int:
    """Insert into `pieces` (one UAV's future) a hover of no length for every conditional
    hold and `after` wait of `uav`'s tasks that has none, before the motion piece that follows
    it (never before the piece in progress now). How many were inserted."""
    added = 0
    for task in (t for t in tasks if t.uav == uav):
        if task.after is not None:  # before the task's first piece (none: it began already)
            first = next((k for k, p in enumerate(pieces) if p.head.task == task.name), None)
            added += _insert_before(pieces, first, t_now, task=None, action="wait", span=None)
        for i, action in enumerate(task.actions):
            if action.kind != "hold" or action.until is None:
                continue
            if any(p.hover and p.head.span == action.span for p in pieces):
                continue  # lowered with a length: the scheduler has it
            later = {a.span for a in task.actions[i + 1 :]}
            k = _first_of(pieces, task.name, later) if later else None
            if k is None:  # the hold ends its task: before whatever comes after the task
                k = _after_task(pieces, task.name)
            added += _insert_before(pieces, k, t_now, task=task.name, action="hold",
                                    span=action.span)  # fmt: skip
    return added


def _first_of(pieces: list[Piece], task: str, spans) -> int | None:
    """The first motion piece of `task` of one of `spans`."""
    for k, p in enumerate(pieces):
        if not p.hover and p.head.task == task and p.head.span in spans:
            return k
    return None


def _after_task(pieces: list[Piece], task: str) -> int | None:
    mine = [k for k, p in enumerate(pieces) if p.head.task == task]
    if not mine or mine[-1] + 1 >= len(pieces):
        return None
    return mine[-1] + 1


def _insert_before(pieces: list[Piece], k: int | None, t_now: float, **head) -> int:
    """A hover of no length before pieces[k], unless the same wait is there already or that
    point is not ahead of now."""
    if k is None or k == 0 or pieces[k].old_t0 <= t_now + 1e-6:
        return 0
    before = pieces[k - 1].head
    if pieces[k - 1].hover and (before.task, before.action, before.span) == (
        head["task"], head["action"], head["span"]):  # fmt: skip
        return 0
    nxt = pieces[k]
    at = nxt.wps[0].p
    wp = replace(nxt.head, t_s=nxt.old_t0, p=at, **head)
    pieces.insert(k, Piece([wp], at, nxt.old_t0, True, False, ["a wait lowered 0 s long"]))
    return 1


def covered_on(ctx):
    """The lowering's coverage time of a task, asked of its refined waypoints."""

    def covered(wps, window, task: str, region, frac: float):
        return ctx.covered_time({window.uav: SimpleNamespace(waypoints=wps)}, window, task,
                                region, frac)  # fmt: skip

    return covered
