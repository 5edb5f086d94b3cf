"""Scene maps with matplotlib: `draw_scene` onto any Axes (plan and runtime plots draw on top)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from knowledge_base.scene import Scene

# matplotlib is imported inside the drawing functions on purpose (not to dodge a cycle): it
# takes about half a second to import, and most commands that import this module never draw.

# Colours and z-orders, shared so overlays (plans, traces) can sit above or below the scene.
COLOURS = {
    "area": "#555555",
    "base": "#1f4e79",
    "zone": "#c0392b",
    "sector": "#c0392b",
    "known": "#4d4d4d",
    "hidden": "#a6a6a6",
    "survivor": "#e67e22",
    "wind": "#2471a3",
}
Z_SCENE, Z_OBSTACLE, Z_LABEL = 1, 3, 6
_QUADRANT_DIR = {"NE": (1, 1), "NW": (-1, 1), "SW": (-1, -1), "SE": (1, -1)}


def draw_scene(
    ax: Any,
    scene: Scene,
    *,
    show_hidden: bool = True,
    base_area_radius_m: float = 50.0,
    extent: str = "area",
    labels: bool = True,
) -> Any:
    """Draw the scene onto a matplotlib Axes and return it.

    `show_hidden` draws obstacles unknown before flight (dashed) and survivors: ground truth;
    with False only what a planner may see is drawn. `extent` is "area" or "zone"."""
    _draw_area(ax, scene, base_area_radius_m)
    _draw_zone(ax, scene, labels)
    for o in scene.obstacles:
        if show_hidden or scene.is_known(o):
            _draw_obstacle(ax, scene, o, labels)
    for w in scene.wind_zones if show_hidden or scene.known.wind_zones else ():
        _draw_wind(ax, w, labels)
    if show_hidden:
        for s in scene.survivors:
            ax.plot(
                *s.position[:2],
                marker="*",
                ms=11,
                color=COLOURS["survivor"],
                mec="black",
                mew=0.5,
                zorder=Z_LABEL,
                linestyle="none",
            )
            if labels:
                ax.annotate(
                    f"{s.id} ({s.thermal:.2f})",
                    s.position[:2],
                    xytext=(5, -10),
                    textcoords="offset points",
                    fontsize=6,
                    color="#7e3f0a",
                    zorder=Z_LABEL,
                )
    _set_view(ax, scene, extent)
    return ax


def _draw_area(ax: Any, scene: Scene, base_area_radius_m: float) -> None:
    from matplotlib.patches import Circle, Rectangle

    (x0, y0), (x1, y1) = scene.area.min, scene.area.max
    ax.add_patch(
        Rectangle(
            (x0, y0),
            x1 - x0,
            y1 - y0,
            fill=False,
            ec=COLOURS["area"],
            lw=1.2,
            ls="--",
            zorder=Z_SCENE,
        )
    )
    ax.annotate(
        f"operating area, ceiling {scene.area.ceiling_m:g} m",
        (x0, y1),
        xytext=(4, -12),
        textcoords="offset points",
        fontsize=7,
        color=COLOURS["area"],
    )
    bx, by = scene.base[0], scene.base[1]
    ax.add_patch(
        Circle(
            (bx, by), base_area_radius_m, fc="#d6e4f0", ec=COLOURS["base"], lw=0.8, zorder=Z_SCENE
        )
    )
    ax.plot(bx, by, marker="s", ms=7, color=COLOURS["base"], zorder=Z_LABEL, linestyle="none")
    ax.annotate(
        "base",
        (bx, by),
        xytext=(8, 6),
        textcoords="offset points",
        fontsize=8,
        color=COLOURS["base"],
        weight="bold",
    )
    for u in scene.uavs:
        ax.plot(*u.position[:2], marker="^", ms=4, color="black", zorder=Z_LABEL, linestyle="none")


def _draw_zone(ax: Any, scene: Scene, labels: bool) -> None:
    from matplotlib.patches import Circle

    (cx, cy), r = scene.zone.center, scene.zone.radius_m
    ax.add_patch(Circle((cx, cy), r, fc="#fbeeee", ec=COLOURS["zone"], lw=1.5, zorder=Z_SCENE))
    ax.plot([cx - r, cx + r], [cy, cy], color=COLOURS["sector"], lw=0.6, ls=":", zorder=Z_SCENE)
    ax.plot([cx, cx], [cy - r, cy + r], color=COLOURS["sector"], lw=0.6, ls=":", zorder=Z_SCENE)
    ax.annotate(
        "disaster zone",
        (cx, cy + r),
        xytext=(0, 4),
        textcoords="offset points",
        ha="center",
        fontsize=8,
        color=COLOURS["zone"],
    )
    if not labels:
        return
    for name, quadrant in scene.zone.sectors.items():
        sx, sy = _QUADRANT_DIR[quadrant]
        d = r * 0.72 / math.sqrt(2)
        ax.text(
            cx + sx * d,
            cy + sy * d,
            f"{name}\n{quadrant}",
            ha="center",
            va="center",
            fontsize=13,
            color=COLOURS["sector"],
            alpha=0.45,
            weight="bold",
            zorder=Z_SCENE,
        )


def _draw_obstacle(ax: Any, scene: Scene, o: Any, labels: bool) -> None:
    from matplotlib.patches import Polygon as MplPolygon

    known = scene.is_known(o)
    colour = COLOURS["known"] if known else COLOURS["hidden"]
    pts = o.footprint().boundary()
    ax.add_patch(
        MplPolygon(
            pts,
            closed=True,
            fc=colour,
            ec="black",
            lw=0.6 if known else 0.5,
            ls="-" if known else "--",
            alpha=0.9 if known else 0.6,
            zorder=Z_OBSTACLE,
        )
    )
    if labels:
        text = f"{o.label or o.id}\n{o.height_m:g} m" + ("" if known else " (unknown)")
        cx, cy = o.center
        ax.annotate(
            text,
            (cx, cy),
            xytext=(7, 5),
            textcoords="offset points",
            fontsize=6,
            color="black" if known else "#666666",
            zorder=Z_LABEL,
        )


def _draw_wind(ax: Any, w: Any, labels: bool) -> None:
    from matplotlib.patches import Circle

    x, y, z = w.center
    ax.add_patch(
        Circle(
            (x, y),
            w.radius_m,
            fc=COLOURS["wind"],
            alpha=0.15,
            ec=COLOURS["wind"],
            lw=1.0,
            ls="-.",
            zorder=Z_OBSTACLE,
        )
    )
    speed = math.hypot(*w.wind_mps[:2])
    if speed > 0:
        scale = 0.6 * w.radius_m / speed
        ax.arrow(
            x,
            y,
            w.wind_mps[0] * scale,
            w.wind_mps[1] * scale,
            width=2.5,
            color=COLOURS["wind"],
            length_includes_head=True,
            zorder=Z_OBSTACLE,
        )
    if labels:
        ax.annotate(
            f"{w.id}: {math.hypot(*w.wind_mps):.1f} m/s at {z:g} m\n"
            f"alert {w.alert_s:g} s, active {w.active_s:g} s",
            (x, y - w.radius_m),
            xytext=(0, -4),
            textcoords="offset points",
            ha="center",
            va="top",
            fontsize=6,
            color=COLOURS["wind"],
            zorder=Z_LABEL,
        )


def _set_view(ax: Any, scene: Scene, extent: str) -> None:
    if extent == "zone":
        (cx, cy), r = scene.zone.center, scene.zone.radius_m * 1.08
        ax.set_xlim(cx - r, cx + r)
        ax.set_ylim(cy - r, cy + r)
    else:
        pad = 40.0
        ax.set_xlim(scene.area.min[0] - pad, scene.area.max[0] + pad)
        ax.set_ylim(scene.area.min[1] - pad, scene.area.max[1] + pad)
    ax.set_aspect("equal")
    ax.set_xlabel("x east (m)")
    ax.set_ylabel("y north (m)")
    ax.grid(True, lw=0.3, alpha=0.5)


def legend_handles() -> list[Any]:
    """Proxy artists explaining the scene's symbols, for `ax.legend(handles=...)`."""
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    return [
        Patch(fc=COLOURS["known"], ec="black", label="obstacle known before flight"),
        Patch(
            fc=COLOURS["hidden"],
            ec="black",
            ls="--",
            alpha=0.6,
            label="obstacle unknown before flight",
        ),
        Patch(fc=COLOURS["wind"], alpha=0.3, label="wind zone"),
        Line2D(
            [],
            [],
            marker="*",
            color=COLOURS["survivor"],
            mec="black",
            ls="none",
            ms=10,
            label="survivor (thermal)",
        ),
        Line2D([], [], marker="^", color="black", ls="none", ms=5, label="UAV pad"),
    ]


def render_scene_png(scene: Scene, path: str | Path, *, dpi: int = 150, **options: Any) -> Path:
    """Write the scene map to a PNG file (Agg backend, no display needed); returns the path."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9, 9))
    ax = fig.add_subplot(1, 1, 1)
    draw_scene(ax, scene, **options)
    ax.legend(handles=legend_handles(), loc="lower right", fontsize=7, framealpha=0.9)
    hidden = sum(1 for o in scene.obstacles if not scene.is_known(o))
    ax.set_title(
        f"{scene.name}: {len(scene.obstacles)} obstacles ({hidden} unknown before flight), "
        f"{len(scene.survivors)} survivors, {len(scene.wind_zones)} wind zones",
        fontsize=9,
    )
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, dpi=dpi, format="png")  # the path given, whatever its suffix
    return out
