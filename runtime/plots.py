"""Plots of a simulation (matplotlib, Agg): flown trajectories over the scene map, coverage maps,
link distances over time against their limits."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle, Polygon  # noqa: E402

from runtime.colours import fleet_colours, id_order  # noqa: E402
from runtime.flight import SimResult  # noqa: E402
from verifier.plan import AIRBORNE_M  # noqa: E402


def _states(result: SimResult) -> tuple[list[float], dict[str, np.ndarray]]:
    rows = [e for e in result.trace_events if e["kind"] == "state"]
    ts = [e["t_s"] for e in rows]
    ids = sorted(rows[0]["uavs"], key=id_order) if rows else []
    return ts, {u: np.array([e["uavs"][u]["p"] for e in rows]) for u in ids}


def _colours(result: SimResult, tracks) -> dict[str, str]:
    return fleet_colours({u: result.roles.get(u, "") for u in tracks})


def _draw_outlines(ax, result: SimResult) -> None:
    """Minimal scene drawing when knowledge_base.mapview cannot draw this scene."""
    v = result.view
    ax.add_patch(Circle(v.zone_center, v.zone_radius_m, fill=False, ls="--", color="gray"))
    for s in v.solids:
        if s.kind == "cylinder":
            ax.add_patch(Circle(s.center[:2], s.half_extents[0], color="saddlebrown", alpha=0.7))
            continue
        c, sn = math.cos(s.yaw_rad), math.sin(s.yaw_rad)
        hx, hy = s.half_extents[0], s.half_extents[1]
        pts = [
            (s.center[0] + c * x - sn * y, s.center[1] + sn * x + c * y)
            for x, y in ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))
        ]
        ax.add_patch(Polygon(pts, color="saddlebrown", alpha=0.7))
    for z in v.wind_zones:
        ax.add_patch(Circle(z.center[:2], z.radius_m, fill=False, color="#2471a3"))
    ax.set_xlim(v.area_min[0], v.area_max[0])
    ax.set_ylim(v.area_min[1], v.area_max[1])


def _scene_background(ax, result: SimResult) -> None:
    try:
        from knowledge_base.mapview import draw_scene

        draw_scene(ax, result.scene, base_area_radius_m=result.limits.base_area_radius_m)
    except Exception:  # noqa: BLE001 - no scene object or no mapview: draw outlines ourselves
        _draw_outlines(ax, result)


def plot_trajectories(result: SimResult, path: Path) -> Path:
    """Flown trajectories over the scene map, with detections."""
    fig, ax = plt.subplots(figsize=(8, 8))
    _scene_background(ax, result)
    _, tracks = _states(result)
    colours = _colours(result, tracks)
    for u, xyz in tracks.items():
        if len(xyz):
            ax.plot(xyz[:, 0], xyz[:, 1], lw=1.0, color=colours[u], label=f"{u} flown")
    for s in result.metrics["survivors"]:
        ax.plot(*s["position"][:2], "*", ms=12, color="gold", mec="k")
    ax.set_aspect("equal")
    ax.set_title(_title(result, "flown trajectories"))
    ax.legend(loc="upper left", fontsize=8)
    return _save(fig, path)


def plot_coverage(result: SimResult, path: Path) -> Path:
    """Mapping and search coverage of the zone (nominal footprint along the flown path)."""
    fig, axes = plt.subplots(1, 2, figsize=(12, 6))
    cov = result.coverage
    for ax, sensor, key in zip(
        axes, ("scene", "infrared"), ("mapping_coverage", "search_coverage"), strict=True
    ):
        r = cov.rasters[sensor]
        img = np.where(np.isfinite(r.first_s), r.first_s, np.nan)
        ext = (r.x0, r.x0 + r.nx * r.cell, r.y0, r.y0 + r.ny * r.cell)
        im = ax.imshow(img, origin="lower", extent=ext, cmap="viridis")
        v = result.view
        ax.add_patch(Circle(v.zone_center, v.zone_radius_m, fill=False, color="k", ls="--"))
        ax.set_title(f"{sensor}: {result.metrics[key]:.1%} of the zone")
        fig.colorbar(im, ax=ax, shrink=0.7, label="first covered at t [s]")
        ax.set_aspect("equal")
    fig.suptitle(_title(result, "coverage"))
    return _save(fig, path)


def _nearest_airborne(xyz: np.ndarray, relays: list[np.ndarray]) -> np.ndarray:
    """Distance to the nearest airborne relay at each state (rule 3: any relay that is up meets
    it, one on its pad none); NaN where no relay is up."""
    d = np.full(len(xyz), np.inf)
    for r in relays:
        d = np.minimum(d, np.where(r[:, 2] >= AIRBORNE_M, np.linalg.norm(xyz - r, axis=1), np.inf))
    d[~np.isfinite(d)] = np.nan
    return d


def plot_links(result: SimResult, path: Path) -> Path:
    """Link distances over time against their limits (to the nearest relay, relay to base)."""
    ts, tracks = _states(result)
    lim, roles, base = result.limits, result.roles, result.view.base
    relays = [u for u, r in roles.items() if r == "relay" and u in tracks]
    fig, ax = plt.subplots(figsize=(10, 4))
    colours = _colours(result, tracks)
    for u, xyz in tracks.items():
        if not len(xyz):
            continue
        if roles.get(u) in ("inspector", "searcher") and relays:
            d = _nearest_airborne(xyz, [tracks[r] for r in relays])
            d[xyz[:, 2] < AIRBORNE_M] = np.nan  # the link rule applies to airborne UAVs only
            ax.plot(ts, d, color=colours[u], label=f"{u} to the nearest relay")
        elif roles.get(u) == "relay":
            ax.plot(
                ts,
                np.linalg.norm(xyz - np.array(base), axis=1),
                color=colours[u],
                label=f"{u} to base",
            )
    ax.axhline(lim.relay_link_m, color="k", ls="--", lw=0.8, label=f"link {lim.relay_link_m:g} m")
    ax.axhline(lim.relay_base_m, color="gray", ls=":", lw=0.8, label=f"base {lim.relay_base_m:g} m")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("distance [m]")
    ax.set_title(_title(result, "link distances"))
    ax.legend(fontsize=8)
    return _save(fig, path)


def write_plots(result: SimResult, out: Path) -> list[Path]:
    """All plots into `out`."""
    return [
        plot_trajectories(result, out / "trajectories.png"),
        plot_coverage(result, out / "coverage.png"),
        plot_links(result, out / "links.png"),
    ]


def _title(result: SimResult, what: str) -> str:
    mark = " [UNVERIFIED]" if result.marks else ""
    return f"{result.view.name}: {what}{mark}"


def _save(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
