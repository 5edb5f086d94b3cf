"""Relay track synthesis: z3 over linear real arithmetic, a 16-gon inscribed in every link
circle, imposed at all merged breakpoint times, re-verified exactly before it is returned."""

from __future__ import annotations

import logging
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from verifier.relay.encode import Encoding, knot_times, static_window
from verifier.relay.follow import follow_track
from verifier.relay.track_check import (
    RelayProblem,
    Timed,
    merged_times,
    timed_problems,
    verify_track,
)

log = logging.getLogger(__name__)

DEFAULT_RLIMIT = 5_000_000  # z3 resource count per check (deterministic, not a timer)
CUT_ROUNDS = 8  # rounds of avoided-region / wind-zone cuts before giving up
WINDOW_KNOTS = 16  # knots per z3 window
COMMIT_KNOTS = 8  # knots kept from each window before the next one
REPAIR_PADS = (4, 6)  # knots each side of a bad stretch of the follower's track re-made by z3
REPAIR_GAP = 4  # violations fewer knots apart than this are mended in one window
MAX_REPAIRS = 12  # stretches mended before the follower's track is given up
MAX_REPAIR_KNOTS = WINDOW_KNOTS  # a longer bad stretch is left to z3's own windows


@dataclass(frozen=True, slots=True)
class RelayResult:
    """status "ok": waypoints re-verified exactly; "infeasible": window_s is where no track can
    serve; "unknown": the solver hit its bound or said unknown (never treated as ok)."""

    waypoints: tuple[Timed, ...] | None
    status: str
    window_s: tuple[float, float] | None = None
    message: str = ""
    margin_m: float | None = None  # smallest link slack of the returned track, exactly measured
    stats: dict = field(default_factory=dict)


def _timed_points(track: Any, uav: str) -> list[Timed]:
    """A UavTrack (waypoints with t_s, p) or a list of (t_s, (x, y, z)), checked and sorted."""
    raw = getattr(track, "waypoints", track)
    out: list[Timed] = []
    for k, w in enumerate(raw):
        try:
            t, p = (w.t_s, w.p) if hasattr(w, "t_s") else (w[0], w[1])
            out.append((float(t), (float(p[0]), float(p[1]), float(p[2]))))
        except (TypeError, ValueError, IndexError) as exc:
            raise ValueError(
                f"served[{uav}].waypoints[{k}]: expected (t_s, (x, y, z)): {exc}"
            ) from exc
    if not out:
        raise ValueError(f"served[{uav}]: empty track")
    if any(b[0] < a[0] for a, b in zip(out, out[1:], strict=False)):
        raise ValueError(f"served[{uav}]: waypoint times are not increasing")
    return out


def _wind_discs(wind_zones: Sequence[Any], margin_m: float) -> list:
    out = []
    for k, w in enumerate(wind_zones):
        try:
            c = tuple(float(v) for v in w.center)
            out.append((c, float(w.radius_m) + margin_m, float(w.active_s)))
        except (AttributeError, TypeError, ValueError) as exc:
            raise ValueError(
                f"wind_zones[{k}]: expected center, radius_m, active_s: {exc}"
            ) from exc
    return out


def _problem(served, link_limits_m, base_xyz, base_limit_m, altitude_m, start, end_t_s,
             max_speed_mps, accel_limit_mps, geofence, margins, avoid, winds,
             base_area_m) -> RelayProblem:  # fmt: skip
    margin_uav_m, margin_base_m, wind_margin_m = margins
    tracks = {uav: _timed_points(tr, uav) for uav, tr in served}
    missing = [u for u in tracks if u not in link_limits_m]
    if missing:
        raise ValueError(f"link_limits_m: no limit for served UAV(s) {', '.join(missing)}")
    t0, p0 = float(start[0]), tuple(float(v) for v in start[1])
    if abs(p0[2] - altitude_m) > 0.01:
        raise ValueError(
            f"start: the relay must be at its altitude {altitude_m:g} m, got z={p0[2]:g}"
        )
    if not end_t_s > t0:
        raise ValueError(f"end_t_s: {end_t_s:g} s is not after the start {t0:g} s")
    xmin, ymin, xmax, ymax = (float(v) for v in geofence)
    m = margin_base_m
    return RelayProblem(
        served=tracks,
        link_m={u: float(link_limits_m[u]) - margin_uav_m for u in tracks},
        base_xyz=tuple(float(v) for v in base_xyz),  # type: ignore[arg-type]
        base_m=float(base_limit_m) - margin_base_m,
        altitude_m=float(altitude_m),
        start_t_s=t0,
        start_xy=(p0[0], p0[1]),
        end_t_s=float(end_t_s),
        max_speed_mps=float(max_speed_mps),
        accel_limit_mps=float(accel_limit_mps),
        box=(xmin + m, ymin + m, xmax - m, ymax - m),
        avoid=[(r, float(mm)) for r, mm in avoid],
        winds=_wind_discs(winds, wind_margin_m),
        base_area_m=float(base_area_m),
    )


def synthesise_track(
    served: Sequence[tuple[str, Any]],
    link_limits_m: dict[str, float],
    base_xyz: Sequence[float],
    base_limit_m: float,
    altitude_m: float,
    start: tuple[float, Sequence[float]],
    end_t_s: float,
    max_speed_mps: float,
    accel_limit_mps: float,
    geofence: Sequence[float],
    margin_uav_m: float = 6.0,
    margin_base_m: float = 3.0,
    avoid: Sequence[tuple[Any, float]] = (),
    wind_zones: Sequence[Any] = (),
    wind_margin_m: float = 0.0,
    ceiling_m: float | None = None,
    rlimit: int = DEFAULT_RLIMIT,
    knot_period_s: float = 5.0,
    base_area_m: float = 50.0,
    method: str = "auto",
    start_velocity_mps: Sequence[float] = (0.0, 0.0),
) -> RelayResult:
    """Synthesise a relay track at altitude_m from `start` = (t_s, xyz) until end_t_s.

    It keeps every served UAV (while airborne outside the base area) within its link limit
    less margin_uav_m, the base within base_limit_m less margin_base_m, the geofence box
    (xmin, ymin, xmax, ymax) less margin_base_m, speed and velocity-change limits (hover at
    both ends), and stays out of avoided regions (region, margin_m) and known wind zones
    (radius + wind_margin_m, from active_s on) by cuts added until the exact check passes.
    method "auto" first tries a fast follower candidate, then z3; "z3" goes straight to z3.
    `start_velocity_mps` (vx, vy): the relay's velocity at `start` (a track re-synthesised in
    flight continues from the relay's current state; default: hover).
    Every returned track has passed the exact re-verification of relay_check.
    """
    if method not in ("auto", "z3"):
        raise ValueError(f"method: expected 'auto' or 'z3', got {method!r}")
    if ceiling_m is not None and altitude_m > ceiling_m:
        return RelayResult(
            None,
            "infeasible",
            None,
            f"relay altitude {altitude_m:g} m is above the ceiling {ceiling_m:g} m",
        )
    prob = _problem(served, link_limits_m, base_xyz, base_limit_m, altitude_m, start, end_t_s,
                    max_speed_mps, accel_limit_mps, geofence,
                    (margin_uav_m, margin_base_m, wind_margin_m), avoid, wind_zones, base_area_m)  # fmt: skip
    prob = replace(
        prob, start_velocity=(float(start_velocity_mps[0]), float(start_velocity_mps[1]))
    )
    knots = knot_times(prob, knot_period_s)
    rejected: list[tuple[int, list[Timed]]] = []  # (violations, candidate)
    for reach_side in (False, True) if method == "auto" else ():
        candidate = follow_track(prob, knots, reach_side)
        if any(c == candidate for _, c in rejected):
            continue  # no wind disc made the two ways of passing differ
        margin, problems = verify_track(prob, candidate)
        if not problems:
            stats = {"knots": len(knots), "method": "follow"}
            return RelayResult(tuple(candidate), "ok", None, "relay track verified", margin, stats)
        log.debug("relay follow candidate rejected: %s", problems[:3])
        rejected.append((len(problems), candidate))
    for _, candidate in sorted(rejected, key=lambda r: r[0]):  # the least wrong mended first
        mended, repairs = _repair(prob, candidate, knots, rlimit)
        if mended is not None:
            margin = verify_track(prob, mended)[0]
            stats = {"knots": len(knots), "method": "follow+z3", "repairs": repairs}
            return RelayResult(tuple(mended), "ok", None, "relay track verified", margin, stats)
    stats = {"knots": len(knots), "method": "z3"}
    window = static_window(prob, Encoding(prob, knots[:2], rlimit), merged_times(prob, knots))
    if window is not None:
        msg = f"no relay position at {prob.altitude_m:g} m keeps every link from t={window[0]:g} to {window[1]:g} s"
        return RelayResult(None, "infeasible", window, msg, stats=stats)
    return _windowed(prob, knots, rlimit, stats)


def _windowed(prob: RelayProblem, knots: list[float], rlimit: int, stats: dict) -> RelayResult:
    """z3 over sliding windows of WINDOW_KNOTS knots, committing COMMIT_KNOTS at a time (a
    global solve is far slower). The first window's constraints are a subset of the whole
    problem's, so its unsat is a proof; a later dead end is reported as unknown."""
    track: list[Timed] = [(knots[0], (*prob.start_xy, prob.altitude_m))]
    i, v0, windows = 0, prob.start_velocity, 0
    while i < len(knots) - 1:
        j = min(i + WINDOW_KNOTS, len(knots) - 1)
        last = j == len(knots) - 1
        sub = replace(prob, start_t_s=knots[i], start_xy=track[-1][1][:2], end_t_s=knots[j],
                      start_velocity=v0, stop_at_end=prob.stop_at_end and last)  # fmt: skip
        enc = Encoding(sub, knots[i : j + 1], rlimit)
        windows += 1
        status, part, note = _solve_window(sub, enc)
        if status != "ok":
            stats["windows"] = windows
            if status == "unsat" and i == 0:
                return _infeasible(enc, stats)
            where = f"in the window from t={knots[i]:g} to {knots[j]:g} s"
            return RelayResult(
                None, "unknown", None, f"relay synthesis {where}: {note}", stats=stats
            )
        n = len(part) - 1 if last else min(COMMIT_KNOTS, len(part) - 1)
        track += part[1 : n + 1]
        (ta, pa), (tb, pb) = track[-2], track[-1]
        v0 = ((pb[0] - pa[0]) / (tb - ta), (pb[1] - pa[1]) / (tb - ta))
        i += n
    stats["windows"] = windows
    margin, problems = verify_track(prob, track)
    if problems:
        return RelayResult(
            None,
            "unknown",
            None,
            f"synthesised track failed re-verification: {problems[0]}",
            stats=stats,
        )
    return RelayResult(tuple(track), "ok", None, "relay track verified", margin, stats)


def _repair(prob: RelayProblem, track: list[Timed], knots: list[float],
            rlimit: int) -> tuple[list[Timed] | None, int]:  # fmt: skip
    """Mend the follower's track where the exact check fails: z3 re-makes a short window around
    each bad stretch, from the track's state where the window starts to the track's position
    and velocity where it ends, so the follower's look-ahead keeps the rest out of dead ends
    (z3's own windows cannot see past their end). (None, n) when a stretch cannot be mended."""
    for n in range(MAX_REPAIRS + 1):
        bad = sorted({_knot_at(knots, t) for t, _ in timed_problems(prob, track)[1]})
        if not bad:
            return track, n
        if n == MAX_REPAIRS:
            break
        hi = bad[0]  # the first stretch: bad knots less than REPAIR_GAP apart
        for k in bad[1:]:
            if k - hi >= REPAIR_GAP:
                break
            hi = k
        lo, hi = bad[0], hi + 1
        for pad in REPAIR_PADS:
            a, b = max(0, lo - pad), min(len(knots) - 1, hi + pad)
            if b - a > MAX_REPAIR_KNOTS:
                return None, n
            part = _mend(prob, track, knots, a, b, rlimit)
            if part is not None:
                track = track[:a] + part + track[b + 1 :]
                break
        else:
            return None, n
    return None, MAX_REPAIRS


def _knot_at(knots: list[float], t: float) -> int:
    """The knot at or just before t."""
    return max(0, bisect_right(knots, t) - 1)


def _velocity(track: list[Timed], k: int) -> tuple[float, float]:
    """The track's velocity on its segment from knot k to k + 1."""
    (ta, pa), (tb, pb) = track[k], track[k + 1]
    return ((pb[0] - pa[0]) / (tb - ta), (pb[1] - pa[1]) / (tb - ta))


def _mend(prob: RelayProblem, track: list[Timed], knots: list[float], a: int, b: int,
          rlimit: int) -> list[Timed] | None:  # fmt: skip
    """z3 over knots a..b, joining the track's state at both ends; None if it finds nothing."""
    last = b == len(knots) - 1
    sub = replace(
        prob,
        start_t_s=knots[a],
        start_xy=track[a][1][:2],
        end_t_s=knots[b],
        start_velocity=prob.start_velocity if a == 0 else _velocity(track, a - 1),
        stop_at_end=prob.stop_at_end or not last,
        end_velocity=prob.end_velocity if last else _velocity(track, b),
        end_xy=prob.end_xy if last else track[b][1][:2],
    )
    status, part, note = _solve_window(sub, Encoding(sub, knots[a : b + 1], rlimit))
    log.debug("relay repair from t=%g to %g s: %s %s", knots[a], knots[b], status, note)
    return part if status == "ok" else None


def _solve_window(prob: RelayProblem, enc: Encoding) -> tuple[str, list[Timed], str]:
    """One window, with avoidance cuts added until its exact check passes."""
    note = "no solve"
    for rnd in range(CUT_ROUNDS + 1):
        verdict = enc.check()
        if verdict == "unknown":
            return "unknown", [], f"z3: {enc.reason_unknown()}"
        if verdict == "unsat":
            if enc.cuts:
                return "cut-unsat", [], "no track with the avoidance cuts chosen"
            return "unsat", [], "unsat after the track committed so far (a dead end, not a proof)"
        track = enc.track()
        problems = verify_track(prob, track)[1]
        if not problems:
            return "ok", track, ""
        note = problems[0]
        if not enc.add_cuts(track):
            break
        log.debug("relay window round %d: %s", rnd, problems[:3])
    return "unknown", [], f"no verified track after {CUT_ROUNDS} rounds of avoidance cuts: {note}"


def _infeasible(enc: Encoding, stats: dict) -> RelayResult:
    core = enc.core_window()
    if core is None:
        return RelayResult(
            None,
            "infeasible",
            None,
            "no relay track: the speed and acceleration limits, the start or the geofence conflict",
            stats=stats,
        )
    msg = f"the relay cannot move fast enough to keep every link between t={core[0]:g} and {core[1]:g} s"
    return RelayResult(None, "infeasible", core, msg, stats=stats)
