"""A plan drawn on the scene map: trajectories per UAV, sensor-on and provisional legs,
and every violation marked where it happens."""

from __future__ import annotations

from pathlib import Path

from runtime.colours import fleet_colours, id_order


def draw_plan(ax, plan, scene, diagnostics=()) -> None:
    """Draw the plan's tracks over the scene (as the planner knows it) and mark violations."""
    from knowledge_base.mapview import draw_scene

    draw_scene(ax, scene, show_hidden=False, labels=True)
    colours = fleet_colours({u: t.role for u, t in plan.uavs.items()})
    for uav in sorted(plan.uavs, key=id_order):
        track, colour = plan.uavs[uav], colours[uav]
        wps = track.waypoints
        ax.plot(
            [w.p[0] for w in wps],
            [w.p[1] for w in wps],
            color=colour,
            lw=0.6,
            alpha=0.5,
            label=f"{uav} ({track.role})",
        )
        for a, b in zip(wps, wps[1:], strict=False):
            if a.sensor != "off":
                ax.plot([a.p[0], b.p[0]], [a.p[1], b.p[1]], color=colour, lw=1.6, alpha=0.8)
            if a.provisional:
                ax.plot([a.p[0], b.p[0]], [a.p[1], b.p[1]], color="black", lw=0.6, ls=":")
    for d in diagnostics:
        c = getattr(d, "counterexample", None)
        if not d.is_error or c is None or not c.positions:
            continue
        for pos in c.positions.values():
            ax.plot(pos[0], pos[1], marker="X", ms=10, color="#ff00ff", mec="black", zorder=20)
        x, y = next(iter(c.positions.values()))[:2]
        when = f" t={c.t_s:.0f}s" if c.t_s is not None else ""
        ax.annotate(
            f"{d.code}{when}",
            (x, y),
            xytext=(6, 6),
            textcoords="offset points",
            fontsize=7,
            color="#8b008b",
            zorder=21,
        )


def plan_png(plan, scene, path: str | Path, *, diagnostics=(), dpi: int = 140) -> Path:
    """Write the plan map to a PNG (Agg backend); returns the path."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 9))
    ax = fig.add_subplot(1, 1, 1)
    draw_plan(ax, plan, scene, diagnostics)
    errors = sum(1 for d in diagnostics if d.is_error)
    ax.set_title(
        f"{plan.mission} on {plan.scene}: {plan.duration_s / 60:.1f} min, "
        f"{errors} error(s) marked; thick: sensor on, dotted: provisional",
        fontsize=9,
    )
    ax.legend(loc="lower right", fontsize=7, framealpha=0.9)
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=dpi, format="png")  # the path given, whatever its suffix
    return out
