"""Tasks that wait on each other in a cycle (CRF-E201): a walk of the waiting graph with an
explicit stack, so a chain of thousands of tasks cannot exhaust Python's recursion."""

from __future__ import annotations

from verifier.resolution.resolved import RTask


def waits_on(tasks: tuple[RTask, ...]) -> dict[str, list[str]]:
    """For each task, the tasks it waits on: its conditions, and its UAV's previous task."""
    deps: dict[str, list[str]] = {t.name: [] for t in tasks}
    last_of: dict[str, str] = {}
    for t in tasks:
        for c in [t.after] + [a.until for a in t.actions]:
            if c is not None:
                deps[t.name].extend(a[1] for a in c.atoms if a[0] in ("done", "covered"))
        if t.uav in last_of:
            deps[t.name].append(last_of[t.uav])
        last_of[t.uav] = t.name
    return deps


def find_cycles(tasks: tuple[RTask, ...]) -> list[list[str]]:
    """Each cycle found by a depth-first walk from the tasks in program order, as the path
    from the first task of the cycle back to itself."""
    deps = waits_on(tasks)
    cycles: list[list[str]] = []
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    for root in deps:
        if state.get(root):
            continue
        path, stack = [root], [iter(deps[root])]
        state[root] = 1
        while stack:
            m = next(stack[-1], None)
            if m is None:
                state[path.pop()] = 2
                stack.pop()
            elif state.get(m) == 1:
                cycles.append(path[path.index(m) :] + [m])
            elif m in deps and not state.get(m):
                state[m] = 1
                path.append(m)
                stack.append(iter(deps[m]))
    return cycles
