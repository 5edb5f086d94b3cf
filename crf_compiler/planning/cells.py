"""Cells of a zone for coordinated map-and-search (issue 15): the disc split into rows stacked in y
(so that a cell's lanes, laid along x, are its long side) and two columns in x, ordered as a
column snake from the cell nearest the base. Each cell is a polygon: the rectangle of its row
and column intersected with a polygon circumscribing the disc, so the cells together cover the
whole zone. Neighbours in the order share an edge, so the mapper mapping one cell and the
searcher searching the one before stay within one relay's reach of each other."""

from __future__ import annotations

import math

from crf_compiler.grounding.context import fmt_point

Point = tuple[float, float]


def clip(poly: list[Point], a: float, b: float, c: float) -> list[Point]:
    """The part of a convex polygon where a*x + b*y <= c."""
    out: list[Point] = []
    for i, p in enumerate(poly):
        q = poly[(i + 1) % len(poly)]
        fp, fq = a * p[0] + b * p[1] - c, a * q[0] + b * q[1] - c
        if fp <= 1e-9:
            out.append(p)
        if fp * fq < 0:
            t = fp / (fp - fq)
            out.append((p[0] + t * (q[0] - p[0]), p[1] + t * (q[1] - p[1])))
    return out


_clip = clip  # the name planning.teams imports


def zone_cells(
    center: Point,
    radius_m: float,
    base_xy: Point,
    rows: int = 4,
    cols: int = 2,
    arc_vertices: int = 72,
) -> list[list[Point]]:
    """The zone's cells in search order: a column snake starting at the row and column nearest
    the base (rows stacked in y, columns in x)."""
    cx, cy = center
    r_out = radius_m / math.cos(math.pi / arc_vertices) + 1.0  # whole-metre vertices stay out
    disc = [
        (
            cx + r_out * math.cos(2 * math.pi * k / arc_vertices),
            cy + r_out * math.sin(2 * math.pi * k / arc_vertices),
        )
        for k in range(arc_vertices)
    ]
    ys = [cy - radius_m + 2 * radius_m * i / rows for i in range(rows + 1)]
    xs = [cx - radius_m + 2 * radius_m * j / cols for j in range(cols + 1)]
    grid: dict[tuple[int, int], list[Point]] = {}
    for i in range(rows):
        for j in range(cols):
            p = disc
            if i > 0:
                p = clip(p, 0.0, -1.0, -ys[i])
            if i < rows - 1:
                p = clip(p, 0.0, 1.0, ys[i + 1])
            if j > 0:
                p = clip(p, -1.0, 0.0, -xs[j])
            if j < cols - 1:
                p = clip(p, 1.0, 0.0, xs[j + 1])
            grid[(i, j)] = p
    bx, by = base_xy
    row_order = list(range(rows))
    if abs(ys[-1] - by) < abs(ys[0] - by):
        row_order.reverse()
    col_order = list(range(cols))
    if abs(xs[-1] - bx) < abs(xs[0] - bx):
        col_order.reverse()
    out = []
    for k, j in enumerate(col_order):
        for i in row_order if k % 2 == 0 else list(reversed(row_order)):
            out.append(grid[(i, j)])
    return out


def polygon_text(points: list[Point]) -> str:
    """A cell as a mission-language region, whole metres, repeated vertices dropped."""
    pts: list[str] = []
    for x, y in points:
        p = fmt_point((round(x), round(y)))
        if not pts or pts[-1] != p:
            pts.append(p)
    if len(pts) > 1 and pts[0] == pts[-1]:
        pts.pop()
    return "polygon " + " ".join(pts)
