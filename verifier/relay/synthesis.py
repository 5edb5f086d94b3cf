"""Relay track synthesis, `synthesise_track(RelayRequest)`: a follower candidate first
(verifier.relay.follow), else z3 over linear real arithmetic, a 16-gon inscribed in every link
circle, imposed at all merged breakpoint times; every track re-verified exactly before it is
returned (verifier.relay.track_check)."""

from __future__ import annotations

import logging
from bisect import bisect_right
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from verifier.relay.encode import Encoding, knot_times, static_window
from verifier.relay.follow import FAR_LOOK_S, LOOK_S, follow_track
from verifier.relay.request import RelayRequest
from verifier.relay.track_check import (
    RelayProblem,
    Timed,
    merged_times,
    timed_problems,
    verify_track,
)

log = logging.getLogger(__name__)

CUT_ROUNDS = 8  # rounds of avoided-region / wind-zone cuts before giving up
WINDOW_KNOTS = 16  # knots per z3 window
COMMIT_KNOTS = 8  # knots kept from each window before the next one
REPAIR_PADS = (4, 6)  # knots each side of a bad stretch of the follower's track re-made by z3
REPAIR_GAP = 4  # violations fewer knots apart than this are mended in one window
MAX_REPAIRS = 12  # stretches mended before the follower's track is given up
MAX_REPAIR_KNOTS = WINDOW_KNOTS  # a longer bad stretch is left to z3's own windows
MAX_KNOTS = 100_000  # knots of one relay track (a count bound: beyond it the answer is unknown)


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


def relay_problem(req: RelayRequest) -> RelayProblem:
    """The request checked and in the solver's terms (link and base limits less their margins,
    the box less the base margin, wind zones as discs). Raises ValueError naming the field."""
    tracks = {uav: _timed_points(tr, uav) for uav, tr in req.served}
    missing = [u for u in tracks if u not in req.link_limits_m]
    if missing:
        raise ValueError(f"link_limits_m: no limit for served UAV(s) {', '.join(missing)}")
    t0, p0 = float(req.start[0]), tuple(float(v) for v in req.start[1])
    if abs(p0[2] - req.altitude_m) > 0.01:
        raise ValueError(
            f"start: the relay must be at its altitude {req.altitude_m:g} m, got z={p0[2]:g}"
        )
    if not req.end_t_s > t0:
        raise ValueError(f"end_t_s: {req.end_t_s:g} s is not after the start {t0:g} s")
    xmin, ymin, xmax, ymax = (float(v) for v in req.geofence)
    m = req.margin_base_m
    return RelayProblem(
        served=tracks,
        link_m={u: float(req.link_limits_m[u]) - req.margin_uav_m for u in tracks},
        base_xyz=tuple(float(v) for v in req.base_xyz),  # type: ignore[arg-type]
        base_m=float(req.base_limit_m) - req.margin_base_m,
        altitude_m=float(req.altitude_m),
        start_t_s=t0,
        start_xy=(p0[0], p0[1]),
        end_t_s=float(req.end_t_s),
        max_speed_mps=float(req.max_speed_mps),
        accel_limit_mps=float(req.accel_limit_mps),
        box=(xmin + m, ymin + m, xmax - m, ymax - m),
        avoid=[(r, float(mm)) for r, mm in req.avoid],
        winds=_wind_discs(req.wind_zones, req.wind_margin_m),
        base_area_m=float(req.base_area_m),
        start_velocity=(float(req.start_velocity_mps[0]), float(req.start_velocity_mps[1])),
    )


def synthesise_track(req: RelayRequest) -> RelayResult:
    """A relay track for `req` (verifier.relay.request.RelayRequest): "ok" with waypoints that
    passed the exact re-verification of verifier.relay.track_check, else "infeasible" (with the
    window where no track can serve) or "unknown". With method "auto" a follower candidate is
    tried first (and mended by z3 where it fails), then z3's sliding windows; with "follow" the
    follower only. An "infeasible" that holds whatever the track's dynamics says why in
    stats["proof"]: "positions" (no relay position keeps every link at some time) or
    "ceiling"."""
    if req.method not in ("auto", "z3", "follow"):
        raise ValueError(f"method: expected 'auto', 'z3' or 'follow', got {req.method!r}")
    if req.ceiling_m is not None and req.altitude_m > req.ceiling_m:
        return RelayResult(
            None,
            "infeasible",
            None,
            f"relay altitude {req.altitude_m:g} m is above the ceiling {req.ceiling_m:g} m",
            stats={"proof": "ceiling"},
        )
    prob = relay_problem(req)
    rlimit = req.rlimit
    if req.knot_period_s > 0 and (prob.end_t_s - prob.start_t_s) / req.knot_period_s > MAX_KNOTS:
        return RelayResult(  # a count bound (issue 20): a window of 10^9 s is not enumerated
            None,
            "unknown",
            None,
            f"the relay window ({prob.end_t_s - prob.start_t_s:.3g} s) needs more than "
            f"{MAX_KNOTS} knots",
        )
    knots = knot_times(prob, req.knot_period_s)
    trouble: list[float] = []  # where the follower's candidates first failed
    # the follower's usual look first, then a farther one, each mended by z3 where it fails
    for look_s in (LOOK_S, FAR_LOOK_S) if req.method in ("auto", "follow") else ():
        found = _followed(prob, knots, rlimit, look_s, trouble)
        if found is not None:
            return found
    stats = {"knots": len(knots), "method": "z3"}
    if trouble:  # for a refiner that may change the served tracks there (never a proof)
        stats["follow_failed_s"] = min(trouble)
    if req.method == "follow":
        stats["method"] = "follow"
        return RelayResult(None, "unknown", None, "no follower track verified", stats=stats)
    window = static_window(prob, Encoding(prob, knots[:2], rlimit), merged_times(prob, knots))
    if window is not None:
        msg = f"no relay position at {prob.altitude_m:g} m keeps every link from t={window[0]:g} to {window[1]:g} s"
        stats["proof"] = "positions"
        return RelayResult(None, "infeasible", window, msg, stats=stats)
    return _windowed(prob, knots, rlimit, stats)


def _followed(prob: RelayProblem, knots: list[float], rlimit: int, look_s: Sequence[float],
              trouble: list[float]) -> RelayResult | None:  # fmt: skip
    """A follower candidate that verifies, else the least wrong one mended by z3, or None
    (when each candidate's first violation is added to `trouble`)."""
    rejected: list[tuple[int, list[Timed]]] = []  # (violations, candidate)
    far = {} if look_s == LOOK_S else {"look_s": max(look_s)}
    memo: dict = {}
    for reach_side in (False, True):
        candidate = follow_track(prob, knots, reach_side, look_s, memo)
        if any(c == candidate for _, c in rejected):
            continue  # no wind disc made the two ways of passing differ
        margin, problems = verify_track(prob, candidate)
        if not problems:
            stats = {"knots": len(knots), "method": "follow", **far}
            return RelayResult(tuple(candidate), "ok", None, "relay track verified", margin, stats)
        log.debug("relay follow candidate rejected: %s", problems[:3])
        rejected.append((len(problems), candidate))
        trouble.append(min(t for t, _ in timed_problems(prob, candidate)[1]))
    for _, candidate in sorted(rejected, key=lambda r: r[0]):  # the least wrong mended first
        mended, repairs = _repair(prob, candidate, knots, rlimit)
        if mended is not None:
            margin = verify_track(prob, mended)[0]
            stats = {"knots": len(knots), "method": "follow+z3", "repairs": repairs, **far}
            return RelayResult(tuple(mended), "ok", None, "relay track verified", margin, stats)
    return None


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
    if _hopeless(prob, track, knots):
        return None, 0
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


def _hopeless(prob: RelayProblem, track: list[Timed], knots: list[float]) -> bool:
    """Whether some bad stretch is too long for _repair's widest window whatever is mended
    before it (an earlier window takes at most `trim` of its first knots; mending never changes
    the track outside its window), so _repair would give up: without the z3 work on earlier
    stretches (2-3 s on avoid-northwest scenes 7 and 8)."""
    bad = sorted({_knot_at(knots, t) for t, _ in timed_problems(prob, track)[1]})
    trim, pad = max(REPAIR_PADS) + 2 - REPAIR_GAP, max(REPAIR_PADS)
    lo = 0
    for i, k in enumerate(bad):
        if i == 0 or k - bad[i - 1] >= REPAIR_GAP:
            lo = k
        hi = k + 1
        inner = lo >= 2 * pad + trim and hi + pad <= len(knots) - 1
        if inner and hi - (lo + trim) + 2 * min(REPAIR_PADS) > MAX_REPAIR_KNOTS:
            return True
    return False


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
