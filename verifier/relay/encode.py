"""The relay problem as z3 linear real arithmetic (SMT-LIB text with integer coefficients):
positions in mm at the relay's knots, inscribed 16-gons for every link, speed and velocity change."""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction

import z3

from knowledge_base.distance import closest_point, point_segment_distance
from verifier.geometry.keepout import clip_half_plane
from verifier.relay.cuts import bad_runs, region_cut, run_cuts
from verifier.relay.track_check import (
    RelayProblem,
    Timed,
    merged_times,
    outside_base,
    position,
)

SIDES = 16
NORMAL_SCALE = 20  # normals rounded to small integers: z3's simplex is far faster on them
SHRINK = 2e-4  # room for rounding: every bound is tightened by this fraction
KINEMATIC_SHRINK = 2e-3  # room for 1 mm rounding on short segments
NORMALS = [
    (round(math.cos((2 * j + 1) * math.pi / SIDES) * NORMAL_SCALE),
     round(math.sin((2 * j + 1) * math.pi / SIDES) * NORMAL_SCALE))
    for j in range(SIDES)
]  # fmt: skip
NORMS = [math.hypot(nx, ny) for nx, ny in NORMALS]


def _apothem() -> float:
    """cos(half the widest angle between neighbouring normals): then {n_j . x <= |n_j| r cos}
    lies inside the disc of radius r, whatever the rounding did to the normals."""
    angles = sorted(math.atan2(ny, nx) for nx, ny in NORMALS)
    gaps = [b - a for a, b in zip(angles, angles[1:], strict=False)]
    gaps.append(angles[0] + 2 * math.pi - angles[-1])
    return math.cos(max(gaps) / 2)


APOTHEM = _apothem()


def _n(v: int) -> str:
    return str(v) if v >= 0 else f"(- {-v})"


def _lin(terms: Sequence[tuple[int, str]]) -> str:
    parts = [f"(* {_n(c)} {v})" for c, v in terms if c != 0]
    return parts[0] if len(parts) == 1 else "(+ " + " ".join(parts) + ")" if parts else "0"


def _rhs(radius_m: float, j: int, shrink: float = SHRINK) -> int:
    """Offset (normal units x mm) of side j of the 16-gon inscribed in radius_m, less 1 mm."""
    if radius_m <= 0:
        return -NORMAL_SCALE
    return math.floor(NORMS[j] * (radius_m * 1000 * APOTHEM * (1 - shrink) - 1))


def _mm(v: float) -> int:
    return round(v * 1000)


def knot_times(prob: RelayProblem, period_s: float) -> list[float]:
    """Start, then every period_s, then the end (a last gap under half a period is merged)."""
    if period_s <= 0:
        raise ValueError(f"knot_period_s: expected > 0, got {period_s}")
    t0, t1 = round(prob.start_t_s, 3), round(prob.end_t_s, 3)
    out = [t0]
    k = 1
    while t0 + k * period_s < t1 - 0.5 * period_s:
        out.append(round(t0 + k * period_s, 3))
        k += 1
    out.append(t1)
    return out


class Encoding:
    """The relay problem in one incremental z3 solver; knots are (x_k, y_k) in mm."""

    def __init__(self, prob: RelayProblem, knots: Sequence[float], rlimit: int):
        self.prob = prob
        self.knots = list(knots)
        self.ms = [_mm(t) for t in self.knots]
        self.times = merged_times(prob, self.knots)
        self.rlimit = rlimit
        self.cuts: set[tuple] = set()
        self.links = self._link_rows()  # (time index, [(coef, var)], rhs) of every link row
        self.count = 0
        self._text = self._hard_text() + "".join(self._assert(r) for r in self.links)
        self.solver = self._new_solver()
        self._parsed = False
        self.last_witness: tuple[int, int] | None = None  # _static_ok's last proof point

    def _new_solver(self) -> z3.Solver:
        s = z3.SolverFor("QF_LRA")
        s.set("rlimit", self.rlimit)
        return s

    def _decls(self) -> str:
        return "".join(
            f"(declare-fun x{k} () Real)(declare-fun y{k} () Real)" for k in range(len(self.knots))
        )

    def _assert(self, row: tuple) -> str:
        self.count += 1
        return f"(assert (<= {_lin(row[1])} {_n(row[2])}))"

    def _segment(self, t: float) -> tuple[int, int, int]:
        """Knot k with knots[k] <= t < knots[k+1], and t as the fraction num/den along it (ms)."""
        tm = _mm(t)
        lo, hi = 0, len(self.ms) - 1
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (mid, hi) if self.ms[mid] <= tm else (lo, mid)
        return lo, tm - self.ms[lo], self.ms[hi] - self.ms[lo]

    def _polygon_rows(self, t: float, centre: Sequence[float], radius_m: float) -> list[tuple]:
        """R(t) - centre inside the 16-gon of radius_m, as rows scaled by the segment length."""
        k, num, den = self._segment(t)
        cx, cy = _mm(centre[0]), _mm(centre[1])
        rows = []
        for j, (nx, ny) in enumerate(NORMALS):
            c = _rhs(radius_m, j)
            if num == 0:
                rows.append((None, [(nx, f"x{k}"), (ny, f"y{k}")], c + nx * cx + ny * cy))
                continue
            a, b = den - num, num
            terms = [
                (nx * a, f"x{k}"),
                (nx * b, f"x{k + 1}"),
                (ny * a, f"y{k}"),
                (ny * b, f"y{k + 1}"),
            ]
            rows.append((None, terms, den * (c + nx * cx + ny * cy)))
        return rows

    def horizontal_radius(self, limit_m: float, z_m: float) -> float:
        """Radius of the link sphere's cut at the relay altitude (negative: out of reach)."""
        dz = self.prob.altitude_m - z_m
        return math.sqrt(limit_m * limit_m - dz * dz) if abs(dz) < limit_m else -1.0

    def _link_rows(self) -> list[tuple]:
        """Rows at the relay's knots only (two variables each, small coefficients): within a
        relay segment a served UAV stays within `dev` of its chord between the two knots, so
        keeping the relay within limit - dev of the chord's ends covers the whole segment."""
        p = self.prob
        rows: list[tuple] = []
        base_r = self.horizontal_radius(p.base_m, p.base_xyz[2])
        for i, t in enumerate(self.knots):
            rows += [(i, r[1], r[2]) for r in self._polygon_rows(t, p.base_xyz, base_r)]
        for uav, limit_m in p.link_m.items():
            pts = p.served[uav]
            for k in range(len(self.knots) - 1):
                ta, tb = self.knots[k], self.knots[k + 1]
                inner = [t for t in self.times if ta < t < tb]
                if not any(outside_base(p, position(pts, t)) for t in [ta, *inner, tb]):
                    continue
                dev = chord_deviation(pts, ta, tb, inner)
                for i, t in ((k, ta), (k + 1, tb)):
                    s = position(pts, t)
                    radius = self.horizontal_radius(limit_m - dev, s[2])
                    rows += [(i, r[1], r[2]) for r in self._polygon_rows(t, s, radius)]
        return rows

    def _hard_text(self) -> str:
        """Declarations, start, geofence, speed and velocity-change limits (never in a core)."""
        p = self.prob
        out = [self._decls(), f"(assert (= x0 {_n(_mm(p.start_xy[0]))}))",
               f"(assert (= y0 {_n(_mm(p.start_xy[1]))}))"]  # fmt: skip
        if p.end_xy is not None:  # a repair rejoins the track it mends
            n = len(self.knots) - 1
            out += [f"(assert (= x{n} {_n(_mm(p.end_xy[0]))}))",
                    f"(assert (= y{n} {_n(_mm(p.end_xy[1]))}))"]  # fmt: skip
        xmin, ymin, xmax, ymax = p.box
        for k in range(1, len(self.knots)):
            out.append(f"(assert (and (<= {_n(math.ceil(xmin * 1000))} x{k}) (<= x{k} {_n(math.floor(xmax * 1000))})"
                       f" (<= {_n(math.ceil(ymin * 1000))} y{k}) (<= y{k} {_n(math.floor(ymax * 1000))})))")  # fmt: skip
        dts = [b - a for a, b in zip(self.ms, self.ms[1:], strict=False)]
        for k, dt in enumerate(dts):
            c = p.max_speed_mps * APOTHEM * (1 - KINEMATIC_SHRINK) * dt
            out += [self._assert((None, self._delta(k, nx, ny, 1), math.floor(c * NORMS[j])))
                    for j, (nx, ny) in enumerate(NORMALS)]  # fmt: skip
        out += self._accel_text(dts)
        return "".join(out)

    def _delta(self, k: int, nx: int, ny: int, w: int) -> list[tuple[int, str]]:
        """w * n . (P_{k+1} - P_k)."""
        return [
            (nx * w, f"x{k + 1}"),
            (-nx * w, f"x{k}"),
            (ny * w, f"y{k + 1}"),
            (-ny * w, f"y{k}"),
        ]

    def _accel_text(self, dts: list[int]) -> list[str]:
        p = self.prob
        a = p.accel_limit_mps * APOTHEM * (1 - KINEMATIC_SHRINK)
        out = []
        v0x, v0y = p.start_velocity
        for j, (nx, ny) in enumerate(NORMALS):  # from the start velocity (hover: zero)
            c = math.floor(a * dts[0] * NORMS[j] + (nx * v0x + ny * v0y) * dts[0])
            out.append(self._assert((None, self._delta(0, nx, ny, 1), c)))
        if p.stop_at_end:  # and to the end velocity (hover, or the mended track's)
            k = len(dts) - 1
            v1x, v1y = p.end_velocity
            out += [self._assert((None, self._delta(k, nx, ny, 1),
                                  math.floor(a * dts[k] * NORMS[j] + (nx * v1x + ny * v1y) * dts[k])))
                    for j, (nx, ny) in enumerate(NORMALS)]  # fmt: skip
        for k in range(len(dts) - 1):  # n . (dP_{k+1} dt_k - dP_k dt_{k+1}) <= a dt_k dt_{k+1}
            for j, (nx, ny) in enumerate(NORMALS):
                terms = self._delta(k + 1, nx, ny, dts[k]) + self._delta(k, nx, ny, -dts[k + 1])
                out.append(
                    self._assert((None, terms, math.floor(a * dts[k] * dts[k + 1] * NORMS[j])))
                )
        return out

    def check(self) -> str:
        """'sat', 'unsat' or 'unknown' (the resource bound hit counts as unknown)."""
        if not self._parsed:
            self.solver = self._new_solver()
            self.solver.from_string(self._text)
            self._parsed = True
        return str(self.solver.check())

    def reason_unknown(self) -> str:
        return self.solver.reason_unknown()

    def track(self) -> list[Timed]:
        """The model's knots, in metres, rounded to 1 mm."""
        m = self.solver.model()
        out = []
        for k, t in enumerate(self.knots):
            xy = []
            for name in (f"x{k}", f"y{k}"):
                v = m.eval(z3.Real(name), model_completion=True)
                xy.append(round(float(Fraction(v.as_fraction())) / 1000, 3) + 0.0)
            out.append((t, (xy[0], xy[1], self.prob.altitude_m)))
        return out

    def add_cuts(self, track: Sequence[Timed]) -> bool:
        """For every relay segment inside an avoided disc or active wind disc, keep both its
        knots beyond the tangent line facing the segment's closest point; every run of segments
        into another avoided region beyond one of its supporting lines (verifier.relay.cuts).
        False if nothing new."""
        added = []
        cuts = [self._cut(track, k, *disc) for k in range(len(track) - 1)
                for disc in self._discs(track[k][0], track[k + 1][0])]  # fmt: skip
        for region, margin_m in self.prob.avoid:
            if not _is_disc(region):  # a sector or polygon: one cut by its boundary per run
                for pts, segs in run_cuts(bad_runs(region, margin_m, track), track):
                    cut = region_cut(region, margin_m, pts)
                    cuts += [None if cut is None else (j, *cut) for j in segs]
        for cut in cuts:
            if cut is not None and cut not in self.cuts:
                self.cuts.add(cut)
                added.append(cut)
        for k, ux, uy, rhs in added:
            for j in (k, k + 1):
                self._text += self._assert((None, [(-ux, f"x{j}"), (-uy, f"y{j}")], -rhs))
        self._parsed = False  # a fresh solver: z3's incremental mode is far slower here
        return bool(added)

    def _discs(self, ta: float, tb: float) -> list[tuple[tuple[float, float], float]]:
        p = self.prob
        out = []
        for region, margin_m in p.avoid:
            if _is_disc(region):
                out.append(_region_disc(region, margin_m))
        for c, radius_m, active_s in p.winds:
            dz = p.altitude_m - c[2]
            if tb > active_s and radius_m > abs(dz):
                out.append(((c[0], c[1]), math.sqrt(radius_m * radius_m - dz * dz)))
        return out

    def _cut(self, track: Sequence[Timed], k: int, c: tuple[float, float], radius_m: float):
        a, b = track[k][1][:2], track[k + 1][1][:2]
        if point_segment_distance(c, a, b) >= radius_m:
            return None
        # push the segment sideways: across the line through its closest point to the centre
        dx, dy = b[0] - a[0], b[1] - a[1]
        foot = closest_point(c, a, b)
        mx, my = foot[0] - c[0], foot[1] - c[1]
        if math.hypot(mx, my) < 1e-6:
            mx, my = (
                (-dy, dx)
                if dx * dx + dy * dy > 0
                else (self.prob.start_xy[0] - c[0], self.prob.start_xy[1] - c[1])
            )
        norm = math.hypot(mx, my) or 1.0
        ux, uy = round(mx / norm * NORMAL_SCALE), round(my / norm * NORMAL_SCALE)
        rhs = math.ceil(
            ux * _mm(c[0])
            + uy * _mm(c[1])
            + math.hypot(ux, uy) * (radius_m * 1000 + 1) * (1 + SHRINK)
        )
        return (k, ux, uy, rhs)

    def core_window(self) -> tuple[float, float] | None:
        """Solve again with one guard per merged time; the unsat core's time span, or None."""
        s = self._new_solver()
        guards = sorted({r[0] for r in self.links if r[0] is not None})
        text = [self._hard_text()] + [f"(declare-fun g{i} () Bool)" for i in guards]
        text += [f"(assert (=> g{r[0]} (<= {_lin(r[1])} {_n(r[2])})))" for r in self.links]
        s.from_string("".join(text))
        if str(s.check(*[z3.Bool(f"g{i}") for i in guards])) != "unsat":
            return None
        core = sorted(int(str(g)[1:]) for g in s.unsat_core())
        return (self.knots[core[0]], self.knots[core[-1]]) if core else None


def chord_deviation(pts: Sequence[Timed], ta: float, tb: float, inner: Sequence[float]) -> float:
    """Largest 3-D distance between the served polyline and its chord from ta to tb (both are
    linear between the merged times, so the largest gap is at one of them)."""
    a, b = position(pts, ta), position(pts, tb)
    worst = 0.0
    for t in inner:
        s = (t - ta) / (tb - ta)
        q = position(pts, t)
        worst = max(worst, math.dist(q, tuple(a[i] + s * (b[i] - a[i]) for i in range(3))))
    return worst + (0.001 if worst else 0.0)


def _is_disc(region) -> bool:
    return getattr(region, "radius", None) is not None and not hasattr(region, "quadrant")


def _region_disc(region, margin_m: float) -> tuple[tuple[float, float], float]:
    """A disc region widened by its margin (others are cut by verifier.relay.cuts)."""
    return (float(region.center[0]), float(region.center[1])), float(region.radius) + margin_m


def _static_rows(enc: Encoding, t: float) -> tuple[tuple[int, int, int, int], list[tuple]]:
    """The box (mm) and the rows (nx, ny, rhs): nx x + ny y <= rhs, of the relay at time t."""
    p = enc.prob
    xmin, ymin, xmax, ymax = p.box
    box = (math.ceil(xmin * 1000), math.floor(xmax * 1000),
           math.ceil(ymin * 1000), math.floor(ymax * 1000))  # fmt: skip
    centres = [(p.base_xyz, p.base_m)]
    for uav, limit_m in p.link_m.items():
        q = position(p.served[uav], t)
        if outside_base(p, q):
            centres.append((q, limit_m))
    rows = []
    for c, limit_m in centres:
        radius = enc.horizontal_radius(limit_m, c[2])
        for j, (nx, ny) in enumerate(NORMALS):
            rows.append((nx, ny, _rhs(radius, j) + nx * _mm(c[0]) + ny * _mm(c[1])))
    return box, rows


def _witness(box: tuple[int, int, int, int], rows: list[tuple]) -> tuple[int, int] | None:
    """A point (mm, integers) that meets the box and every row exactly, or None if none was
    found: the region is clipped in floats, its vertices' mean rounded, then checked in integer
    arithmetic (so a point returned is a proof of feasibility; None proves nothing)."""
    x0, x1, y0, y1 = box
    if x0 > x1 or y0 > y1:
        return None
    poly = [(x0, y0), (x1, y0), (x1, y1), (x0, y1)]
    for nx, ny, rhs in rows:
        poly = clip_half_plane(poly, nx, ny, rhs)
        if len(poly) < 3:
            return None
    x = round(sum(v[0] for v in poly) / len(poly))
    y = round(sum(v[1] for v in poly) / len(poly))
    if not (x0 <= x <= x1 and y0 <= y <= y1):
        return None
    if all(nx * x + ny * y <= rhs for nx, ny, rhs in rows):
        return x, y
    return None


def _meets(point: tuple[int, int] | None, box, rows: list[tuple]) -> bool:
    """Whether an integer point (mm) meets the box and every row exactly."""
    if point is None:
        return False
    x, y = point
    x0, x1, y0, y1 = box
    return x0 <= x <= x1 and y0 <= y <= y1 and all(nx * x + ny * y <= rhs for nx, ny, rhs in rows)


def _static_ok(enc: Encoding, t: float, witness: bool = True) -> bool:
    """Is there any relay position at time t inside every link polygon and the geofence? A
    witness checked in integer arithmetic says yes without z3; z3 decides the rest (and so
    proves every no). `witness=False`: z3 alone (tests compare the two)."""
    box, rows = _static_rows(enc, t)
    if witness and _meets(enc.last_witness, box, rows):
        return True  # the relay position that served a nearby time serves this one too
    found = _witness(box, rows) if witness else None
    if found is not None:
        enc.last_witness = found
        return True
    s = z3.SolverFor("QF_LRA")
    s.set("rlimit", enc.rlimit)
    bx0, bx1, by0, by1 = box
    text = ["(declare-fun x () Real)(declare-fun y () Real)",
            f"(assert (and (<= {_n(bx0)} x) (<= x {_n(bx1)})"
            f" (<= {_n(by0)} y) (<= y {_n(by1)})))"]  # fmt: skip
    text += [f"(assert (<= (+ (* {_n(nx)} x) (* {_n(ny)} y)) {_n(rhs)}))" for nx, ny, rhs in rows]
    s.from_string("".join(text))
    return str(s.check()) != "unsat"


def static_window(
    prob: RelayProblem, enc: Encoding, times: Sequence[float]
) -> tuple[float, float] | None:
    """The first time span in which no single relay position serves every link (edges to 1 ms
    by bisection between breakpoints), or None when every merged time alone is feasible. Times
    after the first infeasible run are not asked: only that run is reported."""
    first = next((i for i, t in enumerate(times) if not _static_ok(enc, t)), None)
    if first is None:
        return None
    last = first
    while last + 1 < len(times) and not _static_ok(enc, times[last + 1]):
        last += 1
    lo = times[first - 1] if first > 0 else None
    hi = times[last + 1] if last + 1 < len(times) else None
    enter = _bisect(enc, lo, times[first]) if lo is not None else times[first]
    leave = _bisect(enc, hi, times[last]) if hi is not None else times[last]
    return (enter, leave)


def _bisect(enc: Encoding, good: float, bad: float) -> float:
    """Narrow a (feasible, infeasible) pair of times to 1 ms; returns the infeasible end."""
    while abs(bad - good) > 0.001:
        mid = round((good + bad) / 2, 3)
        if mid in (good, bad):
            break
        if _static_ok(enc, mid):
            good = mid
        else:
            bad = mid
    return bad
