"""One colour per UAV for every plot and plan view, by role hue: inspectors blue, searchers red
to orange, relays green, each role's UAVs in id order taking its shades (UAV1-UAV3 keep the
paper figures' blue, red and green). Distinct within a fleet of any size: a role with more
UAVs than shades, or a UAV of no known role, takes the next unused colour of a shared list,
then of a golden-angle hue walk."""

from __future__ import annotations

import colorsys
import re

ROLE_SHADES = {
    "inspector": ("#1f77b4", "#6baed6", "#08519c", "#9ecae1", "#3182bd"),
    "searcher": ("#d62728", "#ff7f0e", "#a50f15", "#fc9272", "#e6550d"),
    "relay": ("#2ca02c", "#98df8a", "#006d2c", "#74c476", "#bcbd22"),
}
SPARE = ("#9467bd", "#8c564b", "#e377c2", "#7f7f7f", "#17becf",
         "#c5b0d5", "#c49c94", "#f7b6d2", "#dbdb8d", "#9edae5")  # fmt: skip


def id_order(uav: str) -> tuple:
    """Natural order of ids: UAV2 before UAV10."""
    return tuple(int(p) if p.isdigit() else p for p in re.split(r"(\d+)", uav))


def _walk(k: int) -> str:
    """The k-th colour of a golden-angle walk round the hue circle (never repeats)."""
    h = (0.11 + 0.618033988749895 * k) % 1.0
    r, g, b = colorsys.hsv_to_rgb(h, 0.65, 0.55 + 0.3 * ((k // 7) % 2))
    return f"#{round(r * 255):02x}{round(g * 255):02x}{round(b * 255):02x}"


def fleet_colours(roles: dict[str, str]) -> dict[str, str]:
    """UAV id -> colour (#rrggbb) for the UAVs of `roles` (id -> role), all distinct."""
    out: dict[str, str] = {}
    rank: dict[str, int] = {}
    late = []
    for u in sorted(roles, key=id_order):
        shades = ROLE_SHADES.get(roles[u] or "", ())
        k = rank[roles[u]] = rank.get(roles[u], -1) + 1
        if k < len(shades):
            out[u] = shades[k]
        else:
            late.append(u)
    spare = [c for c in SPARE if c not in out.values()]
    k = 0
    for u in late:
        if spare:
            out[u] = spare.pop(0)
            continue
        while _walk(k) in out.values():
            k += 1
        out[u] = _walk(k)
        k += 1
    return out
