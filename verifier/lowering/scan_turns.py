"""Lawnmower turns: arc-line-arc curves between lanes of unequal length, kept inside a fence.

A turn joins the end A of one lane to the start B of the next (the lane `spacing` away, flown
the other way). In a local frame where A is the origin, the lane ends heading +u and B = (u_b, h)
is left of it, the turn is a left arc of radius rho1 (centre (0, rho1)), a straight line
tangent to both circles, and a left arc of radius rho2 (centre (u_b, h - rho2)) that ends at B
heading -u: a Dubins LSL curve, tangent to both lanes, whose total turn is exactly 180 degrees.
With rho1 = rho2 = h / 2 it is the classic semicircle (the shorter lane prolonged to the
longer one's end); smaller radii bulge less far past the farther lane end, so they fit where a
fence (the mapped ground of a low scan) is tight, at the price of a lower centripetal speed
sqrt(a rho).

Candidate order (fixed, deterministic): every (rho1, rho2) pair of a fixed radius ladder,
sorted by an estimate of its flight time (arcs at min(cruise, sqrt(a rho)), the line at cruise,
plus the time lost slowing down for the arcs); the first one whose points (sampled every
`_CHECK_STEP_M`) are all inside the fence wins. When none fits, the straight connector A-B.
The estimate only ranks shapes; the real timing is `verifier.lowering.kinematics.time_polyline`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cache

import numpy as np

from knowledge_base.kb import load_kb
from knowledge_base.kb_model import Limits
from verifier.lowering.kinematics import _ACCEL_MARGIN

Point = tuple[float, float]
Inside = Callable[[np.ndarray], np.ndarray]  # rotated-frame points (N, 2) -> inside mask (N,)

ARC_STEP_RAD = math.radians(10.0)  # chord angle: keeps v * |du| well under 2 m/s at <= 10 m/s
# Radius ladder as fractions of half the lane spacing (1.0: the semicircle).
_RADIUS_FRACTIONS = (1.0, 0.85, 0.72, 0.6, 0.5, 0.42, 0.35, 0.28, 0.22, 0.17, 0.12, 0.08)
_CHECK_STEP_M = 2.0
_KEY_CHUNK = 16  # shapes per turn whose key points are tested in one round
_MIN_PIECE_M = 1.0  # shorter pieces are merged (a tiny chord would force a slow corner)
# Arcs tighter than this fly slower than sqrt(a rho) (merged pieces, corner plateaus): measured
# against time_polyline, about a second per arc.
_TIGHT_RADIUS_M = 3.0
_TIGHT_PENALTY_S = 1.0


@dataclass(frozen=True, slots=True)
class TurnSpeeds:
    """The speeds the ranking estimate flies: the KB's cruise and its acceleration less the
    kinematics' margin (so the estimate ranks shapes as time_polyline would time them)."""

    cruise_mps: float
    accel_mps2: float

    @classmethod
    def from_limits(cls, limits: Limits) -> TurnSpeeds:
        """From a knowledge base's limits."""
        return cls(limits.cruise_speed_mps, limits.accel_mps2 * _ACCEL_MARGIN)


@cache
def builtin_speeds() -> TurnSpeeds:
    """The built-in knowledge base's turn speeds (when the caller passes none)."""
    return TurnSpeeds.from_limits(load_kb().limits)


def _lost_s(v: np.ndarray, sp: TurnSpeeds) -> np.ndarray:
    """Time lost by slowing from cruise to v and back (one ramp each way)."""
    return (sp.cruise_mps - v) ** 2 / (sp.accel_mps2 * sp.cruise_mps)


def _lsl_table(u_b: np.ndarray, h: np.ndarray, sp: TurnSpeeds) -> dict[str, np.ndarray]:
    """Every radius pair of the ladder for each of M turns (u_b, h: (M,)): radii, line heading
    phi, line length, time estimate, each (M, K). Element by element the arithmetic of one
    turn alone (the transcendental functions see contiguous arrays either way)."""
    u_b, h = np.asarray(u_b, dtype=float), np.asarray(h, dtype=float)
    ladder = np.asarray(_RADIUS_FRACTIONS)[None, :] * h[:, None] / 2
    n = len(_RADIUS_FRACTIONS)
    r1, r2 = np.repeat(ladder, n, axis=1), np.tile(ladder, (1, n))  # meshgrid "ij", raveled
    dx, dy = np.repeat(u_b[:, None], n * n, axis=1), h[:, None] - r2 - r1
    dist = np.hypot(dx, dy)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(dist > 1e-9, (r1 - r2) / dist, 0.0)
    ok = np.abs(ratio) <= 1.0 + 1e-12
    phi = np.arctan2(dy, dx) + np.arcsin(np.clip(ratio, -1.0, 1.0))
    phi = np.where(dist > 1e-9, phi, math.pi / 2)  # concentric equal circles: a semicircle
    phi = (phi + math.pi) % (2 * math.pi) - math.pi
    phi = np.where((phi < 0) & (phi > -1e-9), 0.0, phi)
    phi = np.where((phi > math.pi) & (phi < math.pi + 1e-9), math.pi, phi)
    line = dx * np.cos(phi) + dy * np.sin(phi)
    ok &= (phi >= 0) & (phi <= math.pi) & (line >= -1e-6)
    line = np.maximum(line, 0.0)
    ang1, ang2 = phi, math.pi - phi
    cruise, accel = sp.cruise_mps, sp.accel_mps2
    v1 = np.where(ang1 > 1e-6, np.minimum(cruise, np.sqrt(accel * r1)), cruise)
    v2 = np.where(ang2 > 1e-6, np.minimum(cruise, np.sqrt(accel * r2)), cruise)
    ramp_m = (cruise**2 - np.minimum(v1, v2) ** 2) / accel
    both = np.where(
        line > ramp_m, _lost_s(v1, sp) + _lost_s(v2, sp), _lost_s(np.minimum(v1, v2), sp)
    )
    tight = _TIGHT_PENALTY_S * (
        ((ang1 > 1e-6) & (r1 < _TIGHT_RADIUS_M)).astype(float)
        + ((ang2 > 1e-6) & (r2 < _TIGHT_RADIUS_M)).astype(float)
    )
    t_s = ang1 * r1 / v1 + ang2 * r2 / v2 + line / cruise + both + tight
    return {"r1": r1, "r2": r2, "phi": phi, "ok": ok, "t_s": t_s, "u_b": u_b, "h": h}


def _key_points(r1, r2, phi, u_b, h) -> np.ndarray:
    """(..., P, 2) local-frame sample points of shapes (radii r1, r2, heading phi of turns
    u_b, h, all of one shape; arc starts, quarters, ends): a cheap first fence test."""
    c1x, c1y = np.zeros_like(r1), r1
    c2y = h - r2
    thetas = [np.minimum(phi, ARC_STEP_RAD)] + [phi * f for f in (0.25, 0.5, 0.75, 1.0)]
    pts = [np.stack([c1x + r1 * np.sin(t), c1y - r1 * np.cos(t)], axis=-1) for t in thetas]
    rest = math.pi - phi
    thetas2 = [phi + rest * f for f in (0.25, 0.5, 0.75)] + [
        math.pi - np.minimum(rest, ARC_STEP_RAD)
    ]
    pts += [np.stack([u_b + r2 * np.sin(t), c2y - r2 * np.cos(t)], axis=-1) for t in thetas2]
    return np.stack(pts, axis=-2)


def _arc(center, rho: float, th0: float, th1: float) -> list[tuple[float, float]]:
    """Points of a left arc for headings th0 -> th1 (excluding th0), local frame (the float
    arithmetic of center + rho * (sin, -cos), one point at a time)."""
    if th1 - th0 <= 1e-9:
        return []
    n = max(1, math.ceil((th1 - th0) / ARC_STEP_RAD - 1e-9))
    ths = th0 + (th1 - th0) * np.arange(1, n + 1) / n
    cx, cy = center
    return [(cx + rho * math.sin(t), cy + rho * -math.cos(t)) for t in ths.tolist()]


def _lsl_points(u_b: float, h: float, r1: float, r2: float, phi: float) -> np.ndarray:
    """Local-frame points after A up to B of one arc-line-arc turn."""
    c2 = (u_b, h - r2)
    pts = _arc((0.0, r1), r1, 0.0, phi)
    p2 = (c2[0] + r2 * math.sin(phi), c2[1] + r2 * -math.cos(phi))
    if not pts or np.linalg.norm(np.array(p2) - np.array(pts[-1])) > 1e-9:
        pts.append(p2)
    pts.extend(_arc(c2, r2, phi, math.pi))
    pts[-1] = (u_b, h)
    return _merge_short(np.asarray(pts, dtype=float))


def _merge_short(pts: np.ndarray) -> np.ndarray:
    """Drop vertices whose incoming piece is shorter than _MIN_PIECE_M (B always stays)."""
    keep: list[int] = []
    px, py = 0.0, 0.0
    last = len(pts) - 1
    for k in range(len(pts)):
        x, y = float(pts[k, 0]), float(pts[k, 1])
        if math.hypot(x - px, y - py) >= _MIN_PIECE_M or k == last:
            if k == last and keep:
                qx, qy = pts[keep[-1]]
                if math.hypot(x - qx, y - qy) < _MIN_PIECE_M:
                    keep.pop()  # the previous vertex would leave a tiny last piece
            keep.append(k)
            px, py = x, y
    return pts[keep]


def _densify(start: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """The polyline start -> pts sampled at most _CHECK_STEP_M apart (for the fence check)."""
    chain = np.vstack([start[None, :], pts])
    seg = np.diff(chain, axis=0)
    n = np.maximum(1, np.ceil(np.hypot(seg[:, 0], seg[:, 1]) / _CHECK_STEP_M)).astype(int)
    idx = np.repeat(np.arange(len(seg)), n)
    frac = (np.arange(len(idx)) - np.repeat(np.cumsum(n) - n, n) + 1) / np.repeat(n, n)
    return chain[idx] + frac[:, None] * seg[idx]


def smooth_turn(
    a_rot: Point, b_rot: Point, direction: float, inside: Inside, speeds: TurnSpeeds | None = None
) -> list[Point]:
    """Turn points after lane end `a_rot` up to the next lane start `b_rot` (rotated frame,
    lanes along x; `direction` is +1 when the ending lane flies +x). The fastest arc-line-arc
    shape whose samples `inside` accepts, else the straight connector [b_rot]. `speeds` rank
    the shapes (default: the built-in knowledge base's)."""
    return smooth_turns([(a_rot, b_rot, direction)], inside, speeds)[0]


@dataclass(frozen=True, slots=True)
class _Turn:
    """One turn in its local frame: A = (ax, ay), B = (bx, by), u_b, h, and the mirror signs."""

    ax: float
    ay: float
    bx: float
    by: float
    direction: float
    sgn_y: float
    u_b: float
    h: float

    def to_rot(self, local: np.ndarray) -> np.ndarray:
        """Local points (N, 2) in the rotated frame."""
        return np.column_stack(
            [self.ax + self.direction * local[:, 0], self.ay + self.sgn_y * local[:, 1]]
        )


def smooth_turns(
    turns: list[tuple[Point, Point, float]], inside: Inside, speeds: TurnSpeeds | None = None
) -> list[list[Point]]:
    """smooth_turn of many (a_rot, b_rot, direction) at once, with the same answers: the shape
    tables, the key-point test and each turn's first full test are done for all together."""
    out: list[list[Point] | None] = [None] * len(turns)
    live: list[tuple[int, _Turn]] = []
    for i, ((ax, ay), (bx, by), direction) in enumerate(turns):
        sgn_y = 1.0 if by >= ay else -1.0
        u_b, h = direction * (bx - ax), sgn_y * (by - ay)
        if h <= 1e-6:
            out[i] = [(float(bx), float(by))]
        else:
            live.append((i, _Turn(ax, ay, bx, by, direction, sgn_y, u_b, h)))
    if live:
        table = _lsl_table([t.u_b for _, t in live], [t.h for _, t in live],
                           speeds or builtin_speeds())  # fmt: skip
        rank = np.round(table["t_s"], 9)
        orders = []  # per turn its feasible shapes, fastest first
        for m in range(len(live)):
            order = np.lexsort((np.arange(rank.shape[1]), rank[m]))
            orders.append(order[table["ok"][m, order]].tolist())
        firsts = _first_key_fits(live, table, orders, inside)
        for (i, _), pts in zip(live, _first_fits(live, table, orders, firsts, inside), strict=True):
            out[i] = pts
    return out  # type: ignore[return-value]


def _key_fits(live, table, pairs: list[tuple[int, int]], inside) -> np.ndarray:
    """For (turn m, shape k) pairs: whether all the shape's key points are inside."""
    m_idx = np.array([m for m, _ in pairs])
    k_idx = np.array([k for _, k in pairs])
    local = _key_points(table["r1"][m_idx, k_idx], table["r2"][m_idx, k_idx],
                        table["phi"][m_idx, k_idx], table["u_b"][m_idx], table["h"][m_idx])  # fmt: skip
    ax = np.array([live[m][1].ax for m, _ in pairs])[:, None]
    ay = np.array([live[m][1].ay for m, _ in pairs])[:, None]
    dirs = np.array([live[m][1].direction for m, _ in pairs])[:, None]
    sgns = np.array([live[m][1].sgn_y for m, _ in pairs])[:, None]
    rot = np.stack([ax + dirs * local[..., 0], ay + sgns * local[..., 1]], axis=-1)
    fits = np.asarray(inside(rot.reshape(-1, 2)), dtype=bool)
    return fits.reshape(len(pairs), -1).all(axis=1)


def _first_key_fits(live, table, orders, inside) -> list[int | None]:
    """Per turn the position in its order of the first shape whose key points are inside
    (None: none is). Shapes are tested _KEY_CHUNK at a time from the fastest, all turns
    together: the one that fits is nearly always among the first few."""
    first: list[int | None] = [None] * len(live)
    start = [0] * len(live)
    pending = [m for m in range(len(live)) if orders[m]]
    while pending:
        spans = {m: range(start[m], min(start[m] + _KEY_CHUNK, len(orders[m]))) for m in pending}
        pairs = [(m, orders[m][j]) for m in pending for j in spans[m]]
        fits = iter(_key_fits(live, table, pairs, inside).tolist())
        still = []
        for m in pending:
            hits = [j for j in spans[m] if next(fits)]
            if hits:
                first[m] = hits[0]
            elif spans[m].stop < len(orders[m]):
                start[m] = spans[m].stop
                still.append(m)
        pending = still
    return first


def _shape(turn: _Turn, table, m: int, k: int) -> np.ndarray:
    """Rotated-frame points after A up to B of shape k of turn m."""
    local = _lsl_points(turn.u_b, turn.h, table["r1"][m, k], table["r2"][m, k], table["phi"][m, k])
    return turn.to_rot(local)


def _first_fits(live, table, orders, firsts, inside) -> list[list[Point]]:
    """Per turn the first shape in its order whose key points and densified points are all
    inside (every turn's first candidate tested in one call), else the straight connector."""
    cands = [
        None if j is None else _shape(t, table, m, orders[m][j])
        for m, ((_, t), j) in enumerate(zip(live, firsts, strict=True))
    ]
    samples = [_densify(np.array([t.ax, t.ay]), r) for (_, t), r in zip(live, cands, strict=True)
               if r is not None]  # fmt: skip
    ok = iter(
        np.split(np.asarray(inside(np.vstack(samples)), dtype=bool),
                 np.cumsum([len(x) for x in samples])[:-1])
        if samples else []
    )  # fmt: skip
    out = []
    for m, ((_, t), j) in enumerate(zip(live, firsts, strict=True)):
        rot = cands[m] if j is not None and np.all(next(ok)) else None
        for k in orders[m][j + 1 :] if rot is None and j is not None else ():
            if not _key_fits(live, table, [(m, k)], inside)[0]:
                continue
            cand = _shape(t, table, m, k)
            if np.all(inside(_densify(np.array([t.ax, t.ay]), cand))):
                rot = cand
                break
        if rot is None:
            out.append([(float(t.bx), float(t.by))])
        else:
            rot[-1] = (t.bx, t.by)
            out.append([(x, y) for x, y in rot.tolist()])
    return out


# --- fillets at the corners of keep-out detours ------------------------------------------------

_FILLET_RADII_M = (24.0, 16.0, 11.0, 7.0, 4.5, 3.0)
_FILLET_MAX_TRIM = 0.5  # at most this fraction of each adjacent segment is replaced
_FILLET_SAMPLE_M = 0.5


def _swing(centre: np.ndarray, radial: np.ndarray, angs: np.ndarray) -> np.ndarray:
    """centre + radial rotated by each angle (counter-clockwise)."""
    c, s = np.cos(angs), np.sin(angs)
    return centre + np.column_stack([c * radial[0] - s * radial[1], s * radial[0] + c * radial[1]])


def _fillet(a: np.ndarray, p: np.ndarray, b: np.ndarray, trim_in: float, trim_out: float, blocked,
            radii=_FILLET_RADII_M):  # fmt: skip
    """Points [S, ..., E] of the widest circular fillet of the corner a-p-b (S on a-p, E on
    p-b) of `radii` whose samples are not `blocked`, or None."""
    d1, d2 = p - a, b - p
    l1, l2 = math.hypot(*d1), math.hypot(*d2)
    if l1 < 1e-6 or l2 < 1e-6:
        return None
    u1, u2 = d1 / l1, d2 / l2
    theta = math.acos(max(-1.0, min(1.0, float(u1 @ u2))))
    if theta < math.radians(1.0) or theta > math.radians(170.0):
        return None
    left = u1[0] * u2[1] - u1[1] * u2[0] > 0
    normal = np.array([-u1[1], u1[0]]) if left else np.array([u1[1], -u1[0]])
    for rho in radii:
        t = rho * math.tan(theta / 2)
        if t > trim_in or t > trim_out:
            continue
        start, centre = p - t * u1, p - t * u1 + rho * normal
        step = max(ARC_STEP_RAD, 2 * math.asin(min(1.0, _MIN_PIECE_M / (2 * rho))))
        n = max(1, math.ceil(theta / step - 1e-9))
        radial, sign = start - centre, 1.0 if left else -1.0
        arc = _swing(centre, radial, sign * theta * np.arange(0, n + 1) / n)
        arc[-1] = p + t * u2
        m = max(1, math.ceil(rho * theta / _FILLET_SAMPLE_M))
        exact = _swing(centre, radial, sign * theta * np.linspace(0.0, 1.0, m + 1))
        samples = np.vstack([_densify(arc[0], arc[1:]), exact])  # chords and the arc itself
        if not np.any(blocked(samples[:, 0], samples[:, 1])):
            return arc
    return None


def fillet_detours(points, kinds, blocked, radii=_FILLET_RADII_M) -> tuple[list[Point], list[str]]:
    """Round the corners that touch a "connector" segment (keep-out detours and their joins
    with the lanes) with the widest fillet from a radius ladder (`radii`) that `blocked(xs, ys)`
    (a mask: inside a keep-out) rejects nowhere; corners that no fillet fits stay sharp. Each
    segment gives at most half its length to each end's fillet, so fillets never overlap."""
    pts = np.asarray(points, dtype=float)
    out_pts: list[np.ndarray] = [pts[0]]
    out_kinds: list[str] = []
    for i in range(1, len(pts) - 1):
        k_in, k_out = kinds[i - 1], kinds[i]
        arc = None
        if "connector" in (k_in, k_out):
            trim_in = min(
                _FILLET_MAX_TRIM * float(np.linalg.norm(pts[i] - pts[i - 1])),
                float(np.linalg.norm(pts[i] - out_pts[-1])),
            )
            trim_out = _FILLET_MAX_TRIM * float(np.linalg.norm(pts[i + 1] - pts[i]))
            arc = _fillet(pts[i - 1], pts[i], pts[i + 1], trim_in, trim_out, blocked, radii)
        if arc is None:
            out_pts.append(pts[i])
            out_kinds.append(k_in)
            continue
        out_pts.append(arc[0])
        out_kinds.append(k_in)
        for q in arc[1:]:
            out_pts.append(q)
            out_kinds.append("connector")
    out_pts.append(pts[-1])
    out_kinds.append(kinds[-1])
    return [(float(p[0]), float(p[1])) for p in out_pts], out_kinds
